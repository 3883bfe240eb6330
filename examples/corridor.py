"""Corridor: find a hidden door along a corridor by the draft it lets in (a worked example).

A complete small domain written outside the project's `domains/` package, the one
docs/new_domain.md walks through. An agent stands in a corridor of L cells (0..L-1), starting
at cell 0; one of the cells 1..L-1, uniformly at random, has the exit door. The agent moves
`west` or `east` (cost 1) or tries to `open` the door where it stands: +20 and the episode
ends at the door, -5 anywhere else. After a move it feels a draft or not, the more likely the
closer the door: P(draft) = 0.9 at the door, 0.4 next to it, 0.1 farther away. `open`
observes whether the door opened. The agent's cell is observable (moves are deterministic);
the door's cell is the hidden part of the state, and the belief over it is a vector of L
probabilities that Bayes' rule updates exactly.

Plug it into the command line without installing it, from the repository root:

    pomcp-jax run --domain examples.corridor:make --sims 1024 --episodes 20
    pomcp-jax run --domain examples.corridor:make --length 12 --tree-knowledge rules \\
        --rules examples/corridor.lp

Choices:
- `max_steps` = 4 L: enough to walk the corridor twice and try a few doors; γ = 0.95.
- `reward_range` = 25, the spread between the best (+20) and worst (-5) reward.
- Once the door is open the state is absorbing (reward 0; a move observes no draft, `open`
  observes "opened"), so a particle whose door opened is inconsistent with a real "locked".
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import chex
import jax
import jax.numpy as jnp

from pomcp_jax import rng
from pomcp_jax.domain import ActionAtom, Features, Predicate, Signature

WEST, EAST, OPEN = 0, 1, 2
STILL, DRAFT = 0, 1  # after a move
LOCKED, OPENED = 0, 1  # after `open`

P_DRAFT = (0.9, 0.4, 0.1)  # at the door, next to it, farther away
MOVE_COST, WRONG_DOOR, EXIT_REWARD = -1.0, -5.0, 20.0
DISCOUNT = 0.95
PERCENTS = tuple(range(0, 101, 10))


@chex.dataclass(frozen=True)
class CorridorInstance:
    """The corridor has a single scenario: an empty pytree (the door is part of the state)."""


@chex.dataclass(frozen=True)
class CorridorState:
    """`pos: int32[]` the agent's cell (observable), `door: int32[]` the door's cell
    (hidden), `done: bool[]` the door is open (observable; `step` is then absorbing)."""

    pos: jax.Array
    door: jax.Array
    done: jax.Array


@chex.dataclass(frozen=True)
class CorridorSummary:
    """The exact belief: `p_door: float32[L]`, P(door at cell c); sums to 1."""

    p_door: jax.Array


def _draft_probability(distance: jax.Array) -> jax.Array:
    """P(draft | |agent - door| = distance), float32[...] for int32[...] distances."""
    return jnp.where(distance == 0, P_DRAFT[0],
                     jnp.where(distance == 1, P_DRAFT[1], P_DRAFT[2])).astype(jnp.float32)


def _normalised(p: jax.Array, fallback: jax.Array) -> jax.Array:
    """`p / sum(p)`, or `fallback` where the sum is 0 (an impossible observation)."""
    total = p.sum()
    return jnp.where(total > 0, p / jnp.where(total > 0, total, 1.0), fallback)


@dataclasses.dataclass(frozen=True)
class Corridor:
    """A corridor of `length` cells (L >= 2). Hashable: static under `jit`."""

    length: int = 8

    name: ClassVar[str] = "corridor"
    num_actions: ClassVar[int] = 3
    num_observations: ClassVar[int] = 2
    discount: ClassVar[float] = DISCOUNT
    reward_range: ClassVar[float] = EXIT_REWARD - WRONG_DOOR
    action_names: ClassVar[tuple[str, ...]] = ("west", "east", "open")

    def __post_init__(self):
        if not isinstance(self.length, int) or self.length < 2:
            raise ValueError(f"corridor: length must be an integer >= 2, got {self.length!r}")

    @property
    def max_steps(self) -> int:
        return 4 * self.length

    @property
    def signature(self) -> Signature:
        """Features p_door(C,V), offset(C,D), likeliest(C), p_here(V); actions west, east,
        open (see `features`)."""
        n = self.length
        cell = ("cell",)
        return Signature(
            entities=(("cell", n),),
            values=(("percent", PERCENTS), ("offset", tuple(range(-(n - 1), n)))),
            features=(Predicate("p_door", cell, "percent"),
                      Predicate("offset", cell, "offset"),
                      Predicate("likeliest", cell),
                      Predicate("p_here", (), "percent")),
            actions=(ActionAtom("west", WEST), ActionAtom("east", EAST),
                     ActionAtom("open", OPEN)),
        )

    # ---- scenario and initial belief -------------------------------------------------------

    def sample_instance(self, key: jax.Array) -> CorridorInstance:
        """The one (empty) scenario."""
        del key
        return CorridorInstance()

    def initial_belief(self, key: jax.Array, instance: CorridorInstance, n: int
                       ) -> CorridorState:
        """`n` particles (fields with leading axis n): the agent at 0, the door uniform
        over 1..L-1."""
        del instance
        return CorridorState(pos=jnp.zeros((n,), jnp.int32),
                             door=rng.randint(key, 1, self.length, (n,)),
                             done=jnp.zeros((n,), bool))

    def sample_state(self, key: jax.Array, instance: CorridorInstance) -> CorridorState:
        """The true initial state: one draw of `initial_belief`."""
        return jax.tree_util.tree_map(lambda x: x[0], self.initial_belief(key, instance, 1))

    def initial_summary(self, instance: CorridorInstance) -> CorridorSummary:
        """P(door at c) = 1 / (L - 1) for c >= 1, 0 at the start cell."""
        del instance
        cells = jnp.arange(self.length)
        return CorridorSummary(
            p_door=jnp.where(cells > 0, 1.0 / (self.length - 1), 0.0).astype(jnp.float32))

    # ---- dynamics --------------------------------------------------------------------------

    def _moved(self, pos: jax.Array, action: jax.Array) -> jax.Array:
        """The cell after `action` from `pos` (int32[]); a move into a wall stays."""
        step = jnp.where(action == EAST, 1, jnp.where(action == WEST, -1, 0))
        return jnp.clip(pos + step, 0, self.length - 1).astype(jnp.int32)

    def step(self, key: jax.Array, state: CorridorState, action: jax.Array,
             instance: CorridorInstance
             ) -> tuple[CorridorState, jax.Array, jax.Array, jax.Array]:
        """One transition. `action: int32[]` in 0..2. Returns (next state, obs int32[] in
        0..1, reward float32[], done bool[])."""
        del instance
        action = jnp.asarray(action, jnp.int32)
        live = ~state.done
        is_open = action == OPEN
        pos = jnp.where(live, self._moved(state.pos, action), state.pos)
        opened = live & is_open & (state.pos == state.door)
        done = state.done | opened
        draft = rng.uniform(key) < _draft_probability(jnp.abs(pos - state.door))
        obs = jnp.where(is_open, done, live & draft).astype(jnp.int32)
        reward = jnp.where(is_open, jnp.where(opened, EXIT_REWARD, WRONG_DOOR), MOVE_COST)
        reward = jnp.where(live, reward, 0.0).astype(jnp.float32)
        return CorridorState(pos=pos, door=state.door, done=done), obs, reward, done

    def obs_likelihood(self, state: CorridorState, action: jax.Array, obs: jax.Array,
                       instance: CorridorInstance) -> jax.Array:
        """P(obs | next state `state`, action): float32[]. `open` observes `done` exactly;
        a move feels a draft with `_draft_probability`, none once the door is open."""
        del instance
        opened = jnp.where(obs == state.done.astype(jnp.int32), 1.0, 0.0)
        p = jnp.where(state.done, 0.0, _draft_probability(jnp.abs(state.pos - state.door)))
        felt = jnp.where(obs == DRAFT, p, 1.0 - p)
        return jnp.where(jnp.asarray(action) == OPEN, opened, felt).astype(jnp.float32)

    # ---- knowledge -------------------------------------------------------------------------

    def legal_actions(self, state: CorridorState, instance: CorridorInstance) -> jax.Array:
        """bool[3]: moves that stay in the corridor; `open` always."""
        del instance
        return jnp.stack([state.pos > 0, state.pos < self.length - 1, jnp.bool_(True)])

    def preferred_actions(self, state: CorridorState, summary: CorridorSummary,
                          instance: CorridorInstance) -> jax.Array:
        """bool[3], never all False: the hand policy of examples/corridor.lp (open when
        P(door here) >= 0.6, else walk towards the likeliest cells)."""
        features = self.features(summary, state, instance)
        sure = features["p_here"] >= 60
        towards = features["likeliest"] & ~sure
        west = jnp.any(towards & (features["offset"] < 0))
        east = jnp.any(towards & (features["offset"] > 0))
        open_ = sure | ~(west | east)
        return jnp.stack([west, east, open_])

    # ---- belief summary --------------------------------------------------------------------

    def update_summary(self, summary: CorridorSummary, state: CorridorState,
                       action: jax.Array, obs: jax.Array, instance: CorridorInstance
                       ) -> CorridorSummary:
        """Exact Bayes after `action` from `state` (the state before it) observed `obs`.

        A locked `open` rules the agent's cell out; an opened one puts all mass there. A move
        weighs each cell by the draft's likelihood from the new cell. From a done state, or
        on an impossible observation, the summary is unchanged.
        """
        del instance
        p = summary.p_door
        action = jnp.asarray(action, jnp.int32)
        cells = jnp.arange(self.length)
        here = cells == state.pos
        opened = jnp.where(obs == OPENED, here, ~here) * p
        pos = self._moved(state.pos, action)
        draft = _draft_probability(jnp.abs(cells - pos))
        felt = jnp.where(obs == DRAFT, draft, 1.0 - draft) * p
        new = _normalised(jnp.where(action == OPEN, opened, felt), p)
        return CorridorSummary(p_door=jnp.where(state.done, p, new).astype(jnp.float32))

    def summary_from_particles(self, particles: CorridorState, summary: CorridorSummary,
                               instance: CorridorInstance) -> CorridorSummary:
        """The histogram of the particles' doors (fields with leading axis P)."""
        del instance
        counts = jnp.zeros(self.length, jnp.float32).at[particles.door].add(1.0)
        return CorridorSummary(p_door=_normalised(counts, summary.p_door))

    def sample_from_summary(self, key: jax.Array, summary: CorridorSummary,
                            state: CorridorState, instance: CorridorInstance, n: int
                            ) -> CorridorState:
        """`n` particles: doors drawn from `p_door`, pos and done copied from `state`."""
        del instance
        cdf = jnp.cumsum(summary.p_door)
        u = rng.uniform(key, (n,)) * cdf[-1]
        door = jnp.minimum(jnp.searchsorted(cdf, u, side="right"), self.length - 1)
        return CorridorState(pos=jnp.broadcast_to(state.pos, (n,)),
                             door=door.astype(jnp.int32),
                             done=jnp.broadcast_to(state.done, (n,)))

    # ---- features --------------------------------------------------------------------------

    def features(self, summary: CorridorSummary, state: CorridorState,
                 instance: CorridorInstance) -> Features:
        """The atoms rules see. `p_door: int32[L]` P(door at C) as a percentage rounded
        down to a tenth; `offset: int32[L]` C minus the agent's cell; `likeliest: bool[L]` C
        has the largest P(door) (all ties); `p_here: int32[]` p_door at the agent's cell."""
        del instance
        p = summary.p_door
        # the 1e-4 keeps float error from turning 0.7 into 60
        percent = jnp.clip(jnp.floor(10.0 * p + 1e-4), 0, 10).astype(jnp.int32) * 10
        cells = jnp.arange(self.length, dtype=jnp.int32)
        return {"p_door": percent, "offset": cells - state.pos,
                "likeliest": p >= jnp.max(p), "p_here": percent[state.pos]}


def make(length: int = 8) -> Corridor:
    """The factory `--domain examples.corridor:make` calls (`--length` sets L)."""
    return Corridor(length=length)
