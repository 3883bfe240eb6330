"""Battery: the paper's path-with-recharge-stations POMDP, as pure JAX.

An agent walks a path of L steps from position 0 to the goal L. Every advance may drain its
battery (levels 0..10) by one; the level is hidden and read only through a noisy `check`.
Recharge stations lie at known positions, regenerated per episode; recharging costs 3 but
running dry costs 100 and ends the episode. The domain is small (3 actions, 12 observations)
but has a long horizon, which is why the paper uses it to show rules helping at larger L.
The parameters are those of docs/domains.md "Battery" (the authors' "closed battery" with
every station open).

Decisions where the sources leave room (each pinned by a test):
- Stations are drawn as in the authors' generator: from i = 0, while i + K < L, i += U{1..K}
  and i becomes a station. Position 0 is therefore never a station, the last station s
  satisfies s + K >= L, stations lie in 1..L-1, and for L <= K there are none (the battery,
  full at 10, always reaches the goal). Every gap, including last station -> goal, is 1..K.
- Any integer L >= 1 is accepted; L < 1 (or a non-integer) is a ValueError.
- The state carries a `done` flag: once the episode ended (empty-battery advance or goal),
  `step` is absorbing with reward 0 and observation "none".
- The summary update after an advance conditions on survival: an advance taken at level 0
  ends the episode, so the mass at level 0 is removed before the drop and the rest is
  renormalised (no simulated path continues past a failure). An impossible observation or a
  summary with no surviving mass leaves the summary unchanged rather than dividing by zero.
- `dist_next` counts stations strictly ahead (position > pos): standing on a station, the
  feature is the distance to the following one, or to the goal if there is none.
- `guess(L)` is P(level >= L) rounded as floor(10 p + 1e-4) * 10 so that p = 0.7 computed in
  float32 reads 70, not 60 (`guess_rounding="cumulative"`, the default). The authors' host
  program instead sums the floored percentages of the levels >= L
  (`guess_rounding="per-level"`), which under-reports by up to 10 points per level the
  belief spreads over. Rule files learned on the authors' planner were learned on that
  reading, and their published rules plan as the authors' planner does only with it
  (docs/results.md, "The authors' Battery rules").
- `preferred_actions` (the domain has no classic "smart" knowledge): with
  risk = P(level < dist_next + K), the chance that the charge cannot cover the next stop and
  the one after, recharge is preferred at a station when risk > 0.1; check is preferred when
  0.05 < risk < 0.95 (a reading could change the decision); advance is preferred unless at a
  station with risk >= 0.5. The mask is never all False (advance, or recharge at a station).
"""

from __future__ import annotations

import dataclasses
import operator
from typing import ClassVar

import chex
import jax
import jax.numpy as jnp
import numpy as np

from pomcp_jax import rng
from pomcp_jax.domain import ActionAtom, Features, Predicate, Signature

K = 4  # the largest gap between consecutive stations
MAX_LEVEL = 10
NUM_LEVELS = MAX_LEVEL + 1
NONE = NUM_LEVELS  # observation "none" (11); observations 0..10 are level readings
CHECK, ADVANCE, RECHARGE = 0, 1, 2

P_DROP = 0.8  # probability that an advance drains one level
P_CORRECT = 0.9  # probability that a check reads the true level
CHECK_COST, STEP_COST, RECHARGE_COST = -0.1, -0.1, -3.0
EMPTY_PENALTY, WRONG_RECHARGE_PENALTY, GOAL_REWARD = -100.0, -100.0, 100.0

PERCENTS = tuple(range(0, 101, 10))
GUESS_ROUNDINGS = ("cumulative", "per-level")


def _sensor_table() -> np.ndarray:
    """P(reading | level) for a check: float32[11, 12] (column 11, "none", is 0)."""
    table = np.zeros((NUM_LEVELS, NUM_LEVELS + 1), np.float32)
    for level in range(NUM_LEVELS):
        table[level, level] = P_CORRECT
        if level == MAX_LEVEL:
            table[level, level - 1] += 1 - P_CORRECT
        elif level == 0:
            table[level, 1] += 1 - P_CORRECT
        else:
            table[level, level - 1] += (1 - P_CORRECT) / 2
            table[level, level + 1] += (1 - P_CORRECT) / 2
    return table


SENSOR = _sensor_table()
_FULL = jnp.asarray(np.eye(NUM_LEVELS, dtype=np.float32)[MAX_LEVEL])  # all mass at level 10


@chex.dataclass(frozen=True)
class BatteryInstance:
    """One scenario. `stations: bool[L+1]`, True at the positions with a recharge station."""

    stations: jax.Array


@chex.dataclass(frozen=True)
class BatteryState:
    """One world state: `pos: int32[]` in 0..L, `level: int32[]` in 0..10, and
    `done: bool[]` (the episode ended; `step` is then absorbing)."""

    pos: jax.Array
    level: jax.Array
    done: jax.Array


@chex.dataclass(frozen=True)
class BatterySummary:
    """The belief over the hidden battery level: `level_probs: float32[11]` (sums to 1)."""

    level_probs: jax.Array


def _normalised(probs: jax.Array, fallback: jax.Array) -> jax.Array:
    """`probs / sum(probs)`, or `fallback` where the sum is 0. float32[11]."""
    total = probs.sum()
    return jnp.where(total > 0, probs / jnp.where(total > 0, total, 1.0), fallback)


@dataclasses.dataclass(frozen=True)
class Battery:
    """The battery domain with path length `length` (L) and the `guess_rounding` of the
    feature map (see the module docstring). Hashable: static under `jit`."""

    length: int = 35
    guess_rounding: str = "cumulative"

    name: ClassVar[str] = "battery"
    num_actions: ClassVar[int] = 3
    num_observations: ClassVar[int] = NUM_LEVELS + 1
    discount: ClassVar[float] = 1.0
    reward_range: ClassVar[float] = 50.0
    max_steps: ClassVar[int] = 1000
    action_names: ClassVar[tuple[str, ...]] = ("check", "advance", "recharge")

    def __post_init__(self):
        length = self.length
        try:
            length = operator.index(length) if not isinstance(length, bool) else None
        except TypeError:
            length = None
        if length is None:
            raise ValueError(f"battery: path length must be an integer, got {self.length!r}")
        if length < 1:
            raise ValueError(f"battery: path length must be at least 1, got {length}")
        object.__setattr__(self, "length", int(length))
        if self.guess_rounding not in GUESS_ROUNDINGS:
            raise ValueError(f"battery: unknown guess rounding {self.guess_rounding!r}; "
                             f"choose from {', '.join(GUESS_ROUNDINGS)}")

    @classmethod
    def from_options(cls, length: int | None = None, guess_rounding: str | None = None
                     ) -> Battery:
        """The domain from CLI options (None = the default). ValueError if L < 1."""
        options = {"length": length, "guess_rounding": guess_rounding}
        return cls(**{k: v for k, v in options.items() if v is not None})

    @property
    def signature(self) -> Signature:
        """Features guess(level; percent), dist_next(; distance 0..L), at_station; actions
        check, advance, recharge (no arguments)."""
        return Signature(
            entities=(("level", NUM_LEVELS),),
            values=(("percent", PERCENTS), ("distance", tuple(range(self.length + 1)))),
            features=(
                Predicate("guess", ("level",), "percent"),
                Predicate("dist_next", (), "distance"),
                Predicate("at_station"),
            ),
            actions=(ActionAtom("check", CHECK), ActionAtom("advance", ADVANCE),
                     ActionAtom("recharge", RECHARGE)),
        )

    # -- scenarios and initial states ------------------------------------------------------

    def instance_from_stations(self, positions) -> BatteryInstance:
        """An instance with stations at the given positions (each in 0..L), e.g. for tests
        and fixed layouts. `positions`: a sequence or int array [S]."""
        positions = jnp.asarray(positions, jnp.int32).reshape(-1)
        stations = jnp.zeros(self.length + 1, bool).at[positions].set(True)
        return BatteryInstance(stations=stations)

    def sample_instance(self, key: jax.Array) -> BatteryInstance:
        """Stations at the partial sums of U{1..K} gaps, kept while the previous one + K < L.

        There are at most L - 1 stations (gaps are >= 1 and they stop before L), so L gaps
        are drawn and a prefix of their partial sums is kept: no loop on traced values.
        """
        gaps = rng.randint(key, 1, K + 1, (self.length,))
        positions = jnp.cumsum(gaps)
        previous = positions - gaps  # the station (or start 0) the gap leaves from
        keep = previous + K < self.length
        stations = jnp.zeros(self.length + 1, bool).at[positions].max(keep, mode="drop")
        return BatteryInstance(stations=stations)

    def _start(self) -> BatteryState:
        return BatteryState(pos=jnp.int32(0), level=jnp.int32(MAX_LEVEL), done=jnp.bool_(False))

    def sample_state(self, key: jax.Array, instance: BatteryInstance) -> BatteryState:
        """The start: position 0, level 10 (deterministic; `key` is unused)."""
        del key, instance
        return self._start()

    def initial_belief(self, key: jax.Array, instance: BatteryInstance, n: int
                       ) -> BatteryState:
        """`n` copies of the start state (fields with leading axis n)."""
        del key, instance
        return jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,)), self._start())

    def initial_summary(self, instance: BatteryInstance) -> BatterySummary:
        """All mass at level 10."""
        del instance
        return BatterySummary(level_probs=_FULL)

    # -- dynamics ------------------------------------------------------------------------

    def step(self, key: jax.Array, state: BatteryState, action: jax.Array,
             instance: BatteryInstance
             ) -> tuple[BatteryState, jax.Array, jax.Array, jax.Array]:
        """One transition. `action: int32[]` in 0..2. Returns (next state, obs int32[] in
        0..11, reward float32[], done bool[])."""
        chex.assert_shape(instance.stations, (self.length + 1,))
        action = jnp.asarray(action, jnp.int32)
        u = rng.uniform(key, (2,))
        pos, level = state.pos, state.level

        # check: the true level w.p. 0.9, else a neighbour (forced inwards at 0 and 10)
        down = jnp.where(level == MAX_LEVEL, True, (level != 0) & (u[1] < 0.5))
        misread = jnp.where(down, level - 1, level + 1)
        reading = jnp.where(u[0] < P_CORRECT, level, misread)

        # advance: fails at level 0; else move, maybe drain, and maybe arrive
        empty = level == 0
        adv_pos = jnp.where(empty, pos, pos + 1)
        adv_level = jnp.where(empty | (u[0] >= P_DROP), level, level - 1)
        arrived = ~empty & (adv_pos == self.length)
        adv_reward = jnp.where(empty, EMPTY_PENALTY, jnp.where(arrived, GOAL_REWARD, STEP_COST))

        # recharge: fills at a station, else costs 100 and changes nothing
        at_station = instance.stations[pos]
        rech_level = jnp.where(at_station, MAX_LEVEL, level)
        rech_reward = jnp.where(at_station, RECHARGE_COST, WRONG_RECHARGE_PENALTY)

        is_check, is_adv = action == CHECK, action == ADVANCE
        new = BatteryState(
            pos=jnp.where(is_adv, adv_pos, pos),
            level=jnp.select([is_check, is_adv], [level, adv_level], rech_level),
            done=is_adv & (empty | arrived),
        )
        obs = jnp.where(is_check, reading, NONE)
        reward = jnp.select([is_check, is_adv], [CHECK_COST, adv_reward], rech_reward)

        ended = state.done  # absorbing terminal: nothing moves, nothing is earned
        next_state = jax.tree_util.tree_map(lambda old, nxt: jnp.where(ended, old, nxt),
                                            state, new)
        next_state = next_state.replace(done=ended | new.done)
        obs = jnp.where(ended, NONE, obs).astype(jnp.int32)
        reward = jnp.where(ended, 0.0, reward).astype(jnp.float32)
        return next_state, obs, reward, next_state.done

    def obs_likelihood(self, state: BatteryState, action: jax.Array, obs: jax.Array,
                       instance: BatteryInstance) -> jax.Array:
        """P(obs | next state `state`, action): float32[]. A check (from a live state) reads
        through the sensor table; every other step observes "none" with probability 1."""
        del instance
        sensed = (jnp.asarray(action) == CHECK) & ~state.done
        none = jnp.where(obs == NONE, 1.0, 0.0)
        return jnp.where(sensed, jnp.asarray(SENSOR)[state.level, obs], none).astype(jnp.float32)

    # -- knowledge -----------------------------------------------------------------------

    def legal_actions(self, state: BatteryState, instance: BatteryInstance) -> jax.Array:
        """bool[3]: check and advance always, recharge only at a station."""
        return jnp.stack([jnp.bool_(True), jnp.bool_(True), instance.stations[state.pos]])

    def _dist_next(self, pos: jax.Array, instance: BatteryInstance) -> jax.Array:
        """Distance from `pos` to the first station strictly ahead, or to the goal: int32[]."""
        positions = jnp.arange(self.length + 1, dtype=jnp.int32)
        ahead = instance.stations & (positions > pos)
        return (jnp.min(jnp.where(ahead, positions, self.length)) - pos).astype(jnp.int32)

    def preferred_actions(self, state: BatteryState, summary: BatterySummary,
                          instance: BatteryInstance) -> jax.Array:
        """bool[3], never all False; see the module docstring for the rule."""
        at_station = instance.stations[state.pos]
        need = self._dist_next(state.pos, instance) + K
        risk = jnp.sum(jnp.where(jnp.arange(NUM_LEVELS) < need, summary.level_probs, 0.0))
        recharge = at_station & (risk > 0.1)
        check = (risk > 0.05) & (risk < 0.95)
        advance = ~(at_station & (risk >= 0.5))
        return jnp.stack([check, advance, recharge])

    # -- belief summary ------------------------------------------------------------------

    def update_summary(self, summary: BatterySummary, state: BatteryState, action: jax.Array,
                       obs: jax.Array, instance: BatteryInstance) -> BatterySummary:
        """Exact update after `action` from `state` (the state before) observed `obs`.

        check: Bayes with the sensor table. advance: condition on not having failed (no mass
        at 0), then each level drops by one w.p. 0.8. recharge: all mass to 10 at a station,
        unchanged elsewhere. From a done state, or on an impossible observation, unchanged.
        """
        p = summary.level_probs
        action = jnp.asarray(action)
        sensor = jnp.asarray(SENSOR)[:, jnp.clip(obs, 0, NONE)]
        checked = _normalised(p * sensor, p)
        alive = p.at[0].set(0.0)
        drained = (1 - P_DROP) * alive + P_DROP * jnp.roll(alive, -1)  # alive[0] = 0: no wrap
        advanced = _normalised(drained, p)
        recharged = jnp.where(instance.stations[state.pos], _FULL, p)
        new = jnp.select([action == CHECK, action == ADVANCE], [checked, advanced], recharged)
        return BatterySummary(level_probs=jnp.where(state.done, p, new).astype(jnp.float32))

    def summary_from_particles(self, particles: BatteryState, summary: BatterySummary,
                               instance: BatteryInstance) -> BatterySummary:
        """The histogram of the levels of the live particles (fields with leading axis P);
        `summary` if none is live."""
        del instance
        live = (~particles.done).astype(jnp.float32)
        counts = jnp.zeros(NUM_LEVELS, jnp.float32).at[particles.level].add(live)
        return BatterySummary(level_probs=_normalised(counts, summary.level_probs))

    def sample_from_summary(self, key: jax.Array, summary: BatterySummary, state: BatteryState,
                            instance: BatteryInstance, n: int) -> BatteryState:
        """`n` particles: levels drawn from `level_probs`, pos and done copied from `state`.
        Returns fields with leading axis n."""
        del instance
        cdf = jnp.cumsum(summary.level_probs)
        u = rng.uniform(key, (n,)) * cdf[-1]
        level = jnp.minimum(jnp.searchsorted(cdf, u, side="right"), MAX_LEVEL)
        return BatteryState(pos=jnp.broadcast_to(state.pos, (n,)),
                            level=level.astype(jnp.int32),
                            done=jnp.broadcast_to(state.done, (n,)))

    # -- feature map ---------------------------------------------------------------------

    def features(self, summary: BatterySummary, state: BatteryState,
                 instance: BatteryInstance) -> Features:
        """`guess: int32[11]` (P(level >= L) as a percentage, rounded by `guess_rounding`),
        `dist_next: int32[]`, `at_station: bool[]`."""
        chex.assert_shape(summary.level_probs, (NUM_LEVELS,))
        if self.guess_rounding == "cumulative":
            at_least = jnp.cumsum(summary.level_probs[::-1])[::-1]
            guess = jnp.clip(jnp.floor(10 * at_least + 1e-4), 0, 10).astype(jnp.int32) * 10
        else:
            tenths = jnp.floor(10 * summary.level_probs + 1e-4).astype(jnp.int32) * 10
            guess = jnp.clip(jnp.cumsum(tenths[::-1])[::-1], 0, 100)
        return {
            "guess": guess,
            "dist_next": self._dist_next(state.pos, instance),
            "at_station": instance.stations[state.pos],
        }
