"""Tiger: the classic two-door POMDP (Kaelbling, Littman & Cassandra 1998), as pure JAX.

The smallest domain of the project: a tiger hides behind the left or the right door; the agent
may listen (cost 1, hears the tiger's side correctly with probability 0.85) or open a door
(+10 for the free door, -100 for the tiger's), after which the tiger is placed again uniformly
at random and the problem continues. It is the sanity check for the planner and the particle
filter: the exact belief is one number, so every estimate can be compared with Bayes' rule.

Choices (the classic problem gives only its constants; docs/domains.md "Tiger"):
- Never terminal; `max_steps` = 89 = floor(ln 0.01 / ln 0.95), the horizon after which
  discounting leaves less than 1% of a reward (the rule RockSample uses).
- `reward_range` = 110, the spread between the best (+10) and worst (-100) reward.
- No feature map: `signature` is None and `features` returns an empty dict.
- Every action is legal. The preferred actions are the hand policy: listen, or open the
  free door once the belief is >= 0.95 one way (listening until one side leads by 2 gives
  0.97); its discounted return over the 89 steps is 18.99 ± 30.42 (std, 20,000 episodes).
- The command line's default rollouts are the preferred ones (`rollout_knowledge`). Tiger
  never ends, so a uniform rollout opens a door every 1.5 steps and collects -45 a step on
  average with a std of about 160 over the horizon; against that noise 4096 simulations
  cannot tell "listen once more" from "open now" (a few points apart), and the planner
  opened after about one listen: -68.25 ± 54.14 at 4096 simulations, 8 episodes, seed 0.
  Neither a smaller UCB constant (c = 10: -182.0) nor a shorter horizon (depth 10: -103.5)
  helps, since the noise comes from the first rollout steps. With hand-policy rollouts the
  same run returns +25.40 ± 8.12 (docs/results.md).
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

import chex
import jax
import jax.numpy as jnp

from pomcp_jax import rng
from pomcp_jax.domain import Features, Signature

LISTEN, OPEN_LEFT, OPEN_RIGHT = 0, 1, 2
HEAR_LEFT, HEAR_RIGHT, NONE = 0, 1, 2
LEFT, RIGHT = 0, 1  # where the tiger is

P_HEAR_CORRECT = 0.85
LISTEN_COST, TIGER_PENALTY, TREASURE_REWARD = -1.0, -100.0, 10.0
DISCOUNT = 0.95
CONFIDENT = 0.95  # the hand policy opens a door once P(tiger behind the other) >= this


@chex.dataclass(frozen=True)
class TigerInstance:
    """Tiger has a single scenario: an empty pytree."""


@chex.dataclass(frozen=True)
class TigerState:
    """`tiger: int32[]`, the tiger's door (0 left, 1 right)."""

    tiger: jax.Array


@chex.dataclass(frozen=True)
class TigerSummary:
    """`p_left: float32[]`, the probability that the tiger is behind the left door."""

    p_left: jax.Array


@dataclasses.dataclass(frozen=True)
class Tiger:
    """The classic Tiger problem. Has no parameters; hashable, static under `jit`."""

    name: ClassVar[str] = "tiger"
    num_actions: ClassVar[int] = 3
    num_observations: ClassVar[int] = 3
    discount: ClassVar[float] = DISCOUNT
    reward_range: ClassVar[float] = TREASURE_REWARD - TIGER_PENALTY
    max_steps: ClassVar[int] = math.floor(math.log(0.01) / math.log(DISCOUNT))
    action_names: ClassVar[tuple[str, ...]] = ("listen", "open-left", "open-right")
    signature: ClassVar[Signature | None] = None
    rollout_knowledge: ClassVar[str] = "preferred"  # the CLI's default; see the module doc

    @classmethod
    def from_options(cls) -> Tiger:
        """Tiger takes no options."""
        return cls()

    def sample_instance(self, key: jax.Array) -> TigerInstance:
        """The one (empty) scenario."""
        del key
        return TigerInstance()

    def sample_state(self, key: jax.Array, instance: TigerInstance) -> TigerState:
        """The tiger behind a uniformly random door."""
        del instance
        return TigerState(tiger=rng.randint(key, 0, 2))

    def initial_belief(self, key: jax.Array, instance: TigerInstance, n: int) -> TigerState:
        """`n` particles, each door with probability 1/2 (`tiger: int32[n]`)."""
        del instance
        return TigerState(tiger=rng.randint(key, 0, 2, (n,)))

    def initial_summary(self, instance: TigerInstance) -> TigerSummary:
        """P(left) = 1/2."""
        del instance
        return TigerSummary(p_left=jnp.float32(0.5))

    def step(self, key: jax.Array, state: TigerState, action: jax.Array,
             instance: TigerInstance) -> tuple[TigerState, jax.Array, jax.Array, jax.Array]:
        """One transition. `action: int32[]` in 0..2. Returns (next state, obs int32[] in
        0..2, reward float32[], done bool[] = False)."""
        del instance
        action = jnp.asarray(action, jnp.int32)
        u = rng.uniform(key, (2,))
        tiger = state.tiger
        heard = jnp.where(u[0] < P_HEAR_CORRECT, tiger, 1 - tiger)
        opened = jnp.where(action == OPEN_LEFT, LEFT, RIGHT)
        open_reward = jnp.where(opened == tiger, TIGER_PENALTY, TREASURE_REWARD)
        listen = action == LISTEN
        reset = jnp.where(u[1] < 0.5, LEFT, RIGHT)
        next_state = TigerState(tiger=jnp.where(listen, tiger, reset).astype(jnp.int32))
        obs = jnp.where(listen, heard, NONE).astype(jnp.int32)
        reward = jnp.where(listen, LISTEN_COST, open_reward).astype(jnp.float32)
        return next_state, obs, reward, jnp.bool_(False)

    def obs_likelihood(self, state: TigerState, action: jax.Array, obs: jax.Array,
                       instance: TigerInstance) -> jax.Array:
        """P(obs | next state, action): float32[]. Listening hears the side with 0.85;
        opening observes "none" with probability 1."""
        del instance
        hear = jnp.where(obs == state.tiger, P_HEAR_CORRECT, 1 - P_HEAR_CORRECT)
        hear = jnp.where(obs == NONE, 0.0, hear)
        none = jnp.where(obs == NONE, 1.0, 0.0)
        return jnp.where(jnp.asarray(action) == LISTEN, hear, none).astype(jnp.float32)

    def legal_actions(self, state: TigerState, instance: TigerInstance) -> jax.Array:
        """bool[3], all True."""
        del state, instance
        return jnp.ones(self.num_actions, bool)

    def preferred_actions(self, state: TigerState, summary: TigerSummary,
                          instance: TigerInstance) -> jax.Array:
        """bool[3]: listen, or open the free door once the belief is >= 0.95 one way."""
        del state, instance
        p = summary.p_left
        sure_left, sure_right = p >= CONFIDENT, p <= 1 - CONFIDENT
        return jnp.stack([~(sure_left | sure_right), sure_right, sure_left])

    def update_summary(self, summary: TigerSummary, state: TigerState, action: jax.Array,
                       obs: jax.Array, instance: TigerInstance) -> TigerSummary:
        """Bayes after listening; back to 1/2 after opening (the tiger is re-placed)."""
        del state, instance
        p = summary.p_left
        like_left = jnp.where(obs == HEAR_LEFT, P_HEAR_CORRECT, 1 - P_HEAR_CORRECT)
        like_right = 1 - like_left
        total = p * like_left + (1 - p) * like_right
        posterior = jnp.where(obs == NONE, p, p * like_left / total)
        new = jnp.where(jnp.asarray(action) == LISTEN, posterior, 0.5)
        return TigerSummary(p_left=new.astype(jnp.float32))

    def summary_from_particles(self, particles: TigerState, summary: TigerSummary,
                               instance: TigerInstance) -> TigerSummary:
        """The fraction of particles (leading axis P) with the tiger on the left."""
        del summary, instance
        return TigerSummary(p_left=jnp.mean(particles.tiger == LEFT).astype(jnp.float32))

    def sample_from_summary(self, key: jax.Array, summary: TigerSummary, state: TigerState,
                            instance: TigerInstance, n: int) -> TigerState:
        """`n` particles, left with probability `p_left` (`tiger: int32[n]`)."""
        del state, instance
        left = rng.uniform(key, (n,)) < summary.p_left
        return TigerState(tiger=jnp.where(left, LEFT, RIGHT).astype(jnp.int32))

    def features(self, summary: TigerSummary, state: TigerState,
                 instance: TigerInstance) -> Features:
        """Tiger has no feature map: an empty dict."""
        del summary, state, instance
        return {}
