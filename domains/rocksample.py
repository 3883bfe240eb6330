"""RockSample(N, M) as pure JAX functions (docs/domains.md "RockSample(N, M)").

Why this shape: the planner runs millions of simulated steps inside `jit`/`vmap`, so every
function here is branch-free JAX over small fixed-shape arrays, and the static parameters live
in a frozen, hashable dataclass that `jit` can treat as static. Rock values are the hidden part
of the state; they are packed, with the sampled flags, into `uint32` bitmasks (faster than bool
arrays inside loops), which caps M at 32. Rock positions and the start are an `RockInstance`
pytree, so one compiled planner serves every random scenario of the same (N, M).

Conventions: a cell is (x, y), x to the east, y to the north. Observations are 0 none, 1 good,
2 bad. Actions 0 north, 1 east, 2 south, 3 west, 4 sample, 5+i check rock i. A sampled rock is
worthless: its `valuable` bit is cleared when it is sampled, so `valuable & sampled == 0`
always. Exiting east sets `done`; stepping a done state changes nothing, observes none and
earns 0 (absorbing). Random instances place M distinct rocks on cells other than the start,
which is on the west column (x = 0); hence M <= N*N - 1.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import ClassVar

import chex
import jax
import jax.numpy as jnp

from pomcp_jax import rng
from pomcp_jax.domain import ActionAtom, Predicate, Signature

NONE, GOOD, BAD = 0, 1, 2
NORTH, EAST, SOUTH, WEST, SAMPLE, CHECK = 0, 1, 2, 3, 4, 5

# name -> (N, rock cells (x, y), start (x, y), H)
LAYOUTS: dict[str, tuple[int, tuple[tuple[int, int], ...], tuple[int, int], float]] = {
    "paper-12x4": (12, ((0, 8), (5, 2), (1, 4), (5, 5)), (0, 6), 5.0),
    "paper-24x4": (24, ((6, 20), (17, 14), (7, 4), (17, 5)), (0, 18), 5.0),
    "classic-7x8": (7, ((2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6)),
                    (0, 3), 20.0),
    "classic-11x11": (11, ((0, 3), (0, 7), (1, 8), (2, 4), (3, 3), (3, 8), (4, 3), (5, 8),
                           (6, 1), (9, 3), (9, 9)), (0, 5), 20.0),
}
DEFAULT_LAYOUT = "paper-12x4"
MAX_ROCKS = 32  # rock bits are packed in uint32


@chex.dataclass(frozen=True)
class RockInstance:
    """One scenario. rock_pos: int32[M, 2] distinct (x, y) cells; start: int32[2]."""

    rock_pos: jax.Array
    start: jax.Array


@chex.dataclass(frozen=True)
class RockState:
    """One world state.

    pos: int32[2] agent (x, y); valuable: uint32[] bit i = rock i valuable (hidden);
    sampled: uint32[] bit i = rock i sampled (observable); done: bool[] exited (observable).
    """

    pos: jax.Array
    valuable: jax.Array
    sampled: jax.Array
    done: jax.Array


@chex.dataclass(frozen=True)
class RockSummary:
    """The belief summary carried along simulated paths.

    p_valuable: float32[M] P(rock valuable) (0 once sampled); net: int32[M] good minus bad
    readings so far; checks: int32[M] number of readings so far.
    """

    p_valuable: jax.Array
    net: jax.Array
    checks: jax.Array


def _bits(mask: jax.Array, m: int) -> jax.Array:
    """Unpack uint32[...] bitmasks into bool[..., m]."""
    return ((mask[..., None] >> jnp.arange(m, dtype=jnp.uint32)) & jnp.uint32(1)).astype(bool)


def _layout(name: str) -> tuple[int, tuple[tuple[int, int], ...], tuple[int, int], float]:
    """LAYOUTS[name], or a ValueError listing the valid names."""
    if name not in LAYOUTS:
        raise ValueError(f"unknown RockSample layout {name!r}; choose from {', '.join(LAYOUTS)}")
    return LAYOUTS[name]


def _pack(flags: jax.Array) -> jax.Array:
    """Pack bool[..., m] into uint32[...] (bit i = flags[..., i])."""
    m = flags.shape[-1]
    weights = jnp.left_shift(jnp.uint32(1), jnp.arange(m, dtype=jnp.uint32))
    return jnp.sum(jnp.where(flags, weights, jnp.uint32(0)), axis=-1, dtype=jnp.uint32)


@dataclasses.dataclass(frozen=True)
class RockSample:
    """RockSample(N, M): static parameters (hashable, static under jit) and the pure functions.

    Attributes:
      size: N, the grid side.
      num_rocks: M.
      half_efficiency: H, the sensor's half-efficiency distance (> 0).
      layout: a key of `LAYOUTS` for the fixed layout, or None for random instances.
    """

    size: int
    num_rocks: int
    half_efficiency: float = 20.0
    layout: str | None = None

    name: ClassVar[str] = "rocksample"
    num_observations: ClassVar[int] = 3
    discount: ClassVar[float] = 0.95
    reward_range: ClassVar[float] = 20.0
    max_steps: ClassVar[int] = 89  # floor(ln 0.01 / ln 0.95)

    def __post_init__(self):
        n, m, h = self.size, self.num_rocks, self.half_efficiency
        if self.layout is not None:
            ln, rocks, _, _ = _layout(self.layout)
            if (n, m) != (ln, len(rocks)):
                raise ValueError(f"layout {self.layout!r} is N={ln}, M={len(rocks)}, "
                                 f"not N={n}, M={m}")
        if not isinstance(n, int) or n < 1:
            raise ValueError(f"RockSample size N must be an integer >= 1, got {n!r}")
        if not isinstance(m, int) or m < 1:
            raise ValueError(f"RockSample needs at least one rock, got M={m!r}")
        if m > MAX_ROCKS:
            raise ValueError(f"RockSample supports at most {MAX_ROCKS} rocks (uint32 bits), "
                             f"got M={m}")
        if m > n * n - 1:
            raise ValueError(f"M={m} rocks do not fit an {n}x{n} grid: rocks take distinct "
                             f"cells other than the start, so M <= N*N - 1 = {n * n - 1}")
        if not h > 0:
            raise ValueError(f"half_efficiency H must be > 0, got {h!r}")
        object.__setattr__(self, "half_efficiency", float(h))

    @classmethod
    def from_options(cls, layout: str | None = None, size: int | None = None,
                     rocks: int | None = None, half_efficiency: float | None = None
                     ) -> RockSample:
        """A named layout, or random instances of `size` N with `rocks` M.

        With no layout, size and rocks both given: random instances, H default 20. With none of
        the three: the paper's study layout `paper-12x4`. The layout's H (5 for the paper
        layouts, 20 for the classic ones) can be overridden by `half_efficiency`.
        Raises ValueError for impossible or conflicting options.
        """
        if layout is None and size is None and rocks is None:
            layout = DEFAULT_LAYOUT
        if layout is not None:
            if size is not None or rocks is not None:
                raise ValueError("give either a RockSample layout or size and rocks, not both")
            n, cells, _, h = _layout(layout)
            m = len(cells)
        else:
            if size is None or rocks is None:
                raise ValueError("random RockSample instances need both size and rocks")
            n, m, h = int(size), int(rocks), 20.0
        if half_efficiency is not None:
            h = float(half_efficiency)
        return cls(size=n, num_rocks=m, half_efficiency=h, layout=layout)

    # ---- static attributes ----------------------------------------------------------------

    @property
    def num_actions(self) -> int:
        return self.num_rocks + 5

    @property
    def action_names(self) -> tuple[str, ...]:
        return ("north", "east", "south", "west", "sample") + tuple(
            f"check{i}" for i in range(self.num_rocks))

    @property
    def signature(self) -> Signature:
        n = self.size
        rock = ("rock",)
        return Signature(
            entities=(("rock", self.num_rocks),),
            values=(("percent", tuple(range(0, 101, 10))),
                    ("distance", tuple(range(2 * (n - 1) + 1))),
                    ("delta", tuple(range(-(n - 1), n))),
                    ("quarter", (0, 25, 50, 75, 100))),
            features=(Predicate("guess", rock, "percent"),
                      Predicate("dist", rock, "distance"),
                      Predicate("delta_x", rock, "delta"),
                      Predicate("delta_y", rock, "delta"),
                      Predicate("min_dist", rock),
                      Predicate("max_dist", rock),
                      Predicate("best_guess", rock),
                      Predicate("worst_guess", rock),
                      Predicate("sampled", rock),
                      Predicate("num_sampled", (), "quarter")),
            actions=(ActionAtom("north", NORTH), ActionAtom("east", EAST),
                     ActionAtom("south", SOUTH), ActionAtom("west", WEST),
                     ActionAtom("exit", EAST),
                     ActionAtom("sample", SAMPLE, rock, offset_arg=False),
                     ActionAtom("check", CHECK, rock, offset_arg=True)),
            derived=(Predicate("target", rock),),
        )

    # ---- helpers ----------------------------------------------------------------------------

    # The helpers used inside simulations avoid reductions and gathers over the tiny rock and
    # coordinate axes: XLA:CPU starts a new kernel at each one, and in a rollout step those
    # kernel launches cost more than the arithmetic (written out: rollouts 1.7x faster).

    def _eta(self, pos: jax.Array, rock_pos: jax.Array) -> jax.Array:
        """Sensor accuracy float32[...] for agent pos int32[2] and rock cells int32[..., 2]."""
        dx, dy = rock_pos[..., 0] - pos[0], rock_pos[..., 1] - pos[1]
        d = jnp.sqrt((dx * dx + dy * dy).astype(jnp.float32))
        return 0.5 * (1.0 + jnp.exp2(-d / self.half_efficiency))

    def _here(self, pos: jax.Array, instance: RockInstance) -> jax.Array:
        """bool[M]: which rock lies on cell pos int32[2] (at most one)."""
        return (instance.rock_pos[:, 0] == pos[0]) & (instance.rock_pos[:, 1] == pos[1])

    def _here_bits(self, pos: jax.Array, instance: RockInstance) -> jax.Array:
        """`_here` packed (uint32[], bit i = rock i), as a chain of scalar operations."""
        here = jnp.uint32(0)
        for i in range(self.num_rocks):
            on = (instance.rock_pos[i, 0] == pos[0]) & (instance.rock_pos[i, 1] == pos[1])
            here = here | jnp.where(on, jnp.uint32(1 << i), jnp.uint32(0))
        return here

    def _rock_cell(self, rock: jax.Array, instance: RockInstance) -> jax.Array:
        """`instance.rock_pos[rock]` (int32[2]) for rock int32[] in [0, M), as selects."""
        x, y = jnp.zeros((), jnp.int32), jnp.zeros((), jnp.int32)
        for i in range(self.num_rocks):
            x = jnp.where(rock == i, instance.rock_pos[i, 0], x)
            y = jnp.where(rock == i, instance.rock_pos[i, 1], y)
        return jnp.stack([x, y])

    # ---- scenario and initial belief ---------------------------------------------------------

    def sample_instance(self, key: jax.Array) -> RockInstance:
        """The fixed layout, or M distinct random rock cells and a start (0, y), y uniform.

        key: uint32[2]. Rocks never lie on the start cell.
        """
        n, m = self.size, self.num_rocks
        if self.layout is not None:
            _, cells, start, _ = LAYOUTS[self.layout]
            return RockInstance(rock_pos=jnp.asarray(cells, jnp.int32),
                                start=jnp.asarray(start, jnp.int32))
        k_start, k_cells = rng.split(key)
        y0 = rng.randint(k_start, 0, n)
        score = rng.uniform(k_cells, (n * n,)).at[y0].set(2.0)  # cell c = (c // n, c % n)
        cells = jnp.argsort(score)[:m].astype(jnp.int32)
        return RockInstance(rock_pos=jnp.stack([cells // n, cells % n], axis=-1),
                            start=jnp.stack([jnp.int32(0), y0]))

    def initial_belief(self, key: jax.Array, instance: RockInstance, n: int) -> RockState:
        """`n` particles (leading axis n): the start, nothing sampled, values Bernoulli(0.5)."""
        valuable = _pack(rng.bernoulli(key, 0.5, (n, self.num_rocks)))
        return RockState(pos=jnp.broadcast_to(instance.start, (n, 2)),
                         valuable=valuable,
                         sampled=jnp.zeros((n,), jnp.uint32),
                         done=jnp.zeros((n,), bool))

    def sample_state(self, key: jax.Array, instance: RockInstance) -> RockState:
        """The true initial state: one draw of `initial_belief`."""
        return jax.tree.map(lambda x: x[0], self.initial_belief(key, instance, 1))

    # ---- dynamics ---------------------------------------------------------------------------

    def step(self, key: jax.Array, state: RockState, action: jax.Array,
             instance: RockInstance) -> tuple[RockState, jax.Array, jax.Array, jax.Array]:
        """One transition. key uint32[2], action int32[] in [0, M+5).

        Returns (next state, obs int32[], reward float32[], done bool[]).
        """
        n, m = self.size, self.num_rocks
        action = jnp.asarray(action, jnp.int32)
        live = ~state.done
        is_move = action < SAMPLE
        is_sample = action == SAMPLE
        is_check = action >= CHECK

        x, y = state.pos[0], state.pos[1]
        tx = x + jnp.where(action == EAST, 1, jnp.where(action == WEST, -1, 0))
        ty = y + jnp.where(action == NORTH, 1, jnp.where(action == SOUTH, -1, 0))
        inside = (tx >= 0) & (tx < n) & (ty >= 0) & (ty < n)
        exits = is_move & (action == EAST) & (x == n - 1)
        move_reward = jnp.where(inside, 0.0, jnp.where(exits, 10.0, -100.0))

        here = self._here_bits(state.pos, instance)
        fresh = (here & ~state.sampled) != 0
        good = (here & state.valuable) != 0
        sample_reward = jnp.where(fresh, jnp.where(good, 10.0, -10.0), -100.0)

        rock = jnp.clip(action - CHECK, 0, m - 1)
        eta = self._eta(state.pos, self._rock_cell(rock, instance))
        correct = rng.uniform(key) < eta
        truth = ((state.valuable >> rock.astype(jnp.uint32)) & 1) != 0
        check_obs = jnp.where(truth == correct, GOOD, BAD)

        sampling = live & is_sample
        moved = live & is_move & inside
        next_state = RockState(
            pos=jnp.stack([jnp.where(moved, tx, x), jnp.where(moved, ty, y)]),
            valuable=jnp.where(sampling, state.valuable & ~here, state.valuable),
            sampled=jnp.where(sampling, state.sampled | here, state.sampled),
            done=state.done | (live & exits))
        reward = jnp.where(live, jnp.where(is_move, move_reward,
                                           jnp.where(is_sample, sample_reward, 0.0)), 0.0)
        obs = jnp.where(live & is_check, check_obs, NONE).astype(jnp.int32)
        return next_state, obs, reward.astype(jnp.float32), next_state.done

    def obs_likelihood(self, state: RockState, action: jax.Array, obs: jax.Array,
                       instance: RockInstance) -> jax.Array:
        """P(obs | next state `state`, action): float32[]. Moves and sample observe none."""
        rock = jnp.clip(jnp.asarray(action, jnp.int32) - CHECK, 0, self.num_rocks - 1)
        eta = self._eta(state.pos, self._rock_cell(rock, instance))
        truth = jnp.where(((state.valuable >> rock.astype(jnp.uint32)) & 1) != 0, GOOD, BAD)
        check = jnp.where(obs == truth, eta, jnp.where(obs == NONE, 0.0, 1.0 - eta))
        plain = jnp.where(obs == NONE, 1.0, 0.0)
        return jnp.where((action >= CHECK) & ~state.done, check, plain).astype(jnp.float32)

    # ---- knowledge --------------------------------------------------------------------------

    def legal_actions(self, state: RockState, instance: RockInstance) -> jax.Array:
        """bool[A]: moves that stay on the grid, east always (it exits from the last column),
        sample on an unsampled rock, checks of unsampled rocks."""
        x, y = state.pos[0], state.pos[1]
        sample = (self._here_bits(state.pos, instance) & ~state.sampled) != 0
        checks = [(state.sampled >> i) & 1 == 0 for i in range(self.num_rocks)]
        return jnp.stack([y < self.size - 1, jnp.bool_(True), y > 0, x > 0, sample, *checks])

    def preferred_actions(self, state: RockState, summary: RockSummary,
                          instance: RockInstance) -> jax.Array:
        """bool[A]: Silver's "smart" knowledge (docs/domains.md), never all False.

        On an unsampled rock with net > 0: only sample. Otherwise, with no unsampled rock of
        net >= 0: only east. Else moves toward some such rock along their axis (staying on the
        grid; east whenever one lies east) plus checks of unsampled rocks with P(valuable) not
        0 or 1, fewer than 5 readings and |net| < 2. Falls back to the legal mask if empty.
        """
        m = self.num_rocks
        x, y = state.pos[0], state.pos[1]
        unsampled = ~_bits(state.sampled, m)
        rx, ry = instance.rock_pos[:, 0], instance.rock_pos[:, 1]
        legal = self.legal_actions(state, instance)

        sample_now = jnp.any(self._here(state.pos, instance) & unsampled & (summary.net > 0))
        interesting = unsampled & (summary.net >= 0)
        moves = jnp.stack([jnp.any(interesting & (ry > y)), jnp.any(interesting & (rx > x)),
                           jnp.any(interesting & (ry < y)), jnp.any(interesting & (rx < x))])
        p = summary.p_valuable
        checks = (unsampled & (p != 0.0) & (p != 1.0) & (summary.checks < 5)
                  & (jnp.abs(summary.net) < 2))
        explore = jnp.concatenate([moves & legal[:4], jnp.zeros((1,), bool), checks])

        only = jnp.arange(m + 5) == jnp.where(sample_now, SAMPLE, EAST)
        mask = jnp.where(sample_now | ~jnp.any(interesting), only, explore)
        return jnp.where(jnp.any(mask), mask, legal)

    # ---- belief summary ---------------------------------------------------------------------

    def initial_summary(self, instance: RockInstance) -> RockSummary:
        """The exact summary before any action: p = 0.5, no readings."""
        m = self.num_rocks
        return RockSummary(p_valuable=jnp.full((m,), 0.5, jnp.float32),
                           net=jnp.zeros((m,), jnp.int32), checks=jnp.zeros((m,), jnp.int32))

    def update_summary(self, summary: RockSummary, state: RockState, action: jax.Array,
                       obs: jax.Array, instance: RockInstance) -> RockSummary:
        """Exact Bayes after `action` from `state` (the state before it) observed `obs`.

        A check of rock i updates p[i] with η at the agent's cell and counts the reading;
        a sample sets p := 0 for the rock under the agent; anything else changes nothing.
        """
        m = self.num_rocks
        action = jnp.asarray(action, jnp.int32)
        live = ~state.done
        eta = self._eta(state.pos, instance.rock_pos)  # float32[M]
        p = summary.p_valuable
        like_good = jnp.where(obs == GOOD, eta, 1.0 - eta)  # P(obs | valuable)
        like_bad = jnp.where(obs == GOOD, 1.0 - eta, eta)  # P(obs | not valuable)
        evidence = like_good * p + like_bad * (1.0 - p)
        posterior = jnp.where(evidence > 0, like_good * p / jnp.where(evidence > 0, evidence,
                                                                       1.0), p)
        reading = live & (jnp.arange(m) == action - CHECK) & ((obs == GOOD) | (obs == BAD))
        sampled_now = live & (action == SAMPLE) & self._here(state.pos, instance)
        p = jnp.where(reading, posterior, jnp.where(sampled_now, 0.0, p))
        return RockSummary(p_valuable=p.astype(jnp.float32),
                           net=summary.net + jnp.where(reading, jnp.where(obs == GOOD, 1, -1), 0),
                           checks=summary.checks + reading.astype(jnp.int32))

    def summary_from_particles(self, particles: RockState, summary: RockSummary,
                               instance: RockInstance) -> RockSummary:
        """p_valuable[i] = fraction of the P particles (leading axis) with rock i valuable and
        unsampled; the counters are kept from `summary`."""
        m = self.num_rocks
        live = _bits(particles.valuable & ~particles.sampled, m)  # bool[P, M]
        count = jnp.sum(live, axis=0, dtype=jnp.int32)
        p = count.astype(jnp.float32) / jnp.float32(live.shape[0])
        return summary.replace(p_valuable=p)

    def sample_from_summary(self, key: jax.Array, summary: RockSummary, state: RockState,
                            instance: RockInstance, n: int) -> RockState:
        """`n` particles (leading axis n): rock values ~ Bernoulli(p_valuable) independently
        (the exact posterior: rocks are independent given the history), the observable part
        (pos, sampled, done) copied from `state`."""
        draws = rng.bernoulli(key, summary.p_valuable, (n, self.num_rocks))
        valuable = _pack(draws) & ~state.sampled
        return RockState(pos=jnp.broadcast_to(state.pos, (n, 2)), valuable=valuable,
                         sampled=jnp.broadcast_to(state.sampled, (n,)),
                         done=jnp.broadcast_to(state.done, (n,)))

    # ---- features ---------------------------------------------------------------------------

    def features(self, summary: RockSummary, state: RockState,
                 instance: RockInstance) -> dict[str, jax.Array]:
        """The feature atoms of docs/domains.md (names as in `signature`).

        Returns guess, dist, delta_x, delta_y: int32[M]; min_dist, max_dist, best_guess,
        worst_guess, sampled: bool[M]; num_sampled: int32[]. The extremes range over unsampled
        rocks only (all ties hold; all False when every rock is sampled).
        """
        m = self.num_rocks
        # Per rock as scalars, reductions as chains: inside the search this runs at every
        # new node, and XLA:CPU ends a kernel at each reduction (`_max` in tree.py says why).
        sampled = [(state.sampled >> i) & 1 == 1 for i in range(m)]
        p = summary.p_valuable
        # the 1e-4 keeps float error from turning 0.7 into 60
        guess = [jnp.clip(jnp.floor(10.0 * p[i] + 1e-4), 0, 10).astype(jnp.int32) * 10
                 for i in range(m)]
        dx = [instance.rock_pos[i, 0] - state.pos[0] for i in range(m)]
        dy = [instance.rock_pos[i, 1] - state.pos[1] for i in range(m)]
        dist = [jnp.abs(a) + jnp.abs(b) for a, b in zip(dx, dy)]

        def extremes(v):
            big, small = jnp.iinfo(jnp.int32).max, jnp.iinfo(jnp.int32).min
            lo = functools.reduce(jnp.minimum, [jnp.where(s, big, x) for s, x in zip(sampled, v)])
            hi = functools.reduce(jnp.maximum, [jnp.where(s, small, x)
                                                for s, x in zip(sampled, v)])
            return (jnp.stack([~s & (x == lo) for s, x in zip(sampled, v)]),
                    jnp.stack([~s & (x == hi) for s, x in zip(sampled, v)]))

        min_dist, max_dist = extremes(dist)
        worst_guess, best_guess = extremes(guess)
        k = functools.reduce(jnp.add, [s.astype(jnp.int32) for s in sampled])
        # the percentage rounded down to a quarter, looked up (an integer division would
        # be a kernel of its own)
        num_sampled = functools.reduce(
            lambda acc, j: jnp.where(k == j, jnp.int32((100 * j // m) // 25 * 25), acc),
            range(m + 1), jnp.zeros((), jnp.int32))
        return {"guess": jnp.stack(guess), "dist": jnp.stack(dist), "delta_x": jnp.stack(dx),
                "delta_y": jnp.stack(dy), "min_dist": min_dist, "max_dist": max_dist,
                "best_guess": best_guess, "worst_guess": worst_guess,
                "sampled": jnp.stack(sampled), "num_sampled": num_sampled}

    def features_from_particles(self, particles: RockState, summary: RockSummary,
                                state: RockState, instance: RockInstance
                                ) -> dict[str, jax.Array]:
        """`features` of the summary estimated from particles (leading axis P)."""
        return self.features(self.summary_from_particles(particles, summary, instance),
                             state, instance)
