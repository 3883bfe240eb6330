"""What the planner, the rules compiler and the learner need from a POMDP domain.

A domain is a frozen, hashable dataclass of static parameters (so it can be a `static_argnums`
of `jax.jit`) whose methods are pure JAX functions. Array data that varies per scenario (rock
positions, station positions) lives in an `Instance` pytree, passed explicitly. Shapes below are
for one unbatched call; everything vmaps over a leading batch axis.

The feature map turns a belief summary plus the observable part of a state into `Features`: a
dict from feature predicate name to a dense array indexed by the predicate's entity arguments.
A functional atom `guess(R,V)` (one value per rock) is `int32[M]` holding V; a boolean atom
`sampled(R)` is `bool[M]`; a 0-ary boolean `at_station` is `bool[]`; `num_sampled(N)` is
`int32[]`. The `Signature` says which is which, so that a compiler, a verifier and a learner can
read feature arrays without knowing the domain.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Protocol

import jax

Instance = Any  # a pytree of arrays: one scenario
State = Any  # a pytree of arrays: one (or, with a leading axis, many) world states
Summary = Any  # a pytree of arrays: the belief summary carried along simulated paths
Features = dict[str, jax.Array]


@dataclasses.dataclass(frozen=True)
class Predicate:
    """A feature predicate.

    Attributes:
      name: the ASP predicate name, e.g. "guess".
      args: the entity domain of each entity argument, e.g. ("rock",); () for 0-ary.
      value: the name of the value range of the last argument for a functional atom
        (`guess(R,V)` has args ("rock",) and value "percent"), or None for a boolean atom.
    """

    name: str
    args: tuple[str, ...] = ()
    value: str | None = None

    @property
    def arity(self) -> int:
        return len(self.args) + (self.value is not None)


@dataclasses.dataclass(frozen=True)
class ActionAtom:
    """How ASP action atoms map to action indices.

    A ground atom `name(t1, ..., tk)` suggests action `action + t1` when `offset_arg` is True
    (e.g. `check(R)` -> 5 + R), else `action` whatever its arguments (e.g. `sample(R)` -> 4,
    `east` or `east(R)` -> 1). `args` are the entity domains of the head's arguments used for
    learning (the groundings G(A_i) of the paper); rule files may write extra arguments.
    """

    name: str
    action: int
    args: tuple[str, ...] = ()
    offset_arg: bool = False


@dataclasses.dataclass(frozen=True)
class Signature:
    """Everything a compiler or learner may assume about a domain's features and actions.

    Attributes:
      entities: entity domain name -> number of entities (indices 0..n-1), e.g. {"rock": 4}.
      values: value range name -> the sorted tuple of values a feature can take.
      features: the feature predicates, in a fixed order.
      actions: the action atoms.
      derived: predicates that rules may derive and a learner may learn with a labeller
        (e.g. target(R)), as boolean predicates over entity domains.
    """

    entities: tuple[tuple[str, int], ...]
    values: tuple[tuple[str, tuple[int, ...]], ...]
    features: tuple[Predicate, ...]
    actions: tuple[ActionAtom, ...]
    derived: tuple[Predicate, ...] = ()

    def entity_size(self, name: str) -> int:
        return dict(self.entities)[name]

    def value_range(self, name: str) -> tuple[int, ...]:
        return dict(self.values)[name]

    def feature(self, name: str) -> Predicate:
        for p in self.features:
            if p.name == name:
                return p
        raise KeyError(name)

    def action_atom(self, name: str) -> ActionAtom:
        for a in self.actions:
            if a.name == name:
                return a
        raise KeyError(name)


class Domain(Protocol):
    """The interface every domain implements (see domains/rocksample.py for the reference).

    Static attributes: `name`, `num_actions` (A), `num_observations` (O), `discount`,
    `reward_range` (the default UCB constant c), `max_steps` (real episode limit and
    simulation depth horizon), `action_names` (tuple[str, A]) and `signature`
    (None for domains without a feature map, e.g. Tiger).
    """

    name: str
    num_actions: int
    num_observations: int
    discount: float
    reward_range: float
    max_steps: int
    action_names: tuple[str, ...]
    signature: Signature | None

    def sample_instance(self, key: jax.Array) -> Instance:
        """A random scenario (or the fixed layout, for named layouts)."""

    def sample_state(self, key: jax.Array, instance: Instance) -> State:
        """The true initial state of an episode, drawn from the initial belief."""

    def initial_belief(self, key: jax.Array, instance: Instance, n: int) -> State:
        """`n` particles from the initial belief (leading axis n)."""

    def initial_summary(self, instance: Instance) -> Summary:
        """The exact belief summary before any action."""

    def step(self, key: jax.Array, state: State, action: jax.Array, instance: Instance
             ) -> tuple[State, jax.Array, jax.Array, jax.Array]:
        """One transition: returns (next state, obs int32[], reward float32[], done bool[])."""

    def obs_likelihood(self, state: State, action: jax.Array, obs: jax.Array,
                       instance: Instance) -> jax.Array:
        """P(obs | next state `state`, action): float32[], used to weight particles."""

    def legal_actions(self, state: State, instance: Instance) -> jax.Array:
        """bool[A]: depends on the observable part of `state` only."""

    def preferred_actions(self, state: State, summary: Summary, instance: Instance
                          ) -> jax.Array:
        """bool[A], never all False: the domain's hand-written smart knowledge."""

    def update_summary(self, summary: Summary, state: State, action: jax.Array,
                       obs: jax.Array, instance: Instance) -> Summary:
        """Exact Bayes update of the summary after `action` from `state` observed `obs`.

        `state` is the state *before* the action; only its observable part is read.
        """

    def summary_from_particles(self, particles: State, summary: Summary,
                               instance: Instance) -> Summary:
        """The root summary: probabilities estimated from particles (leading axis P), the
        history counters (if any) kept from `summary`."""

    def sample_from_summary(self, key: jax.Array, summary: Summary, state: State,
                            instance: Instance, n: int) -> State:
        """`n` particles drawn from the belief the summary describes, with the observable
        part copied from `state` (reinvigoration after particle depletion)."""

    def features(self, summary: Summary, state: State, instance: Instance) -> Features:
        """The feature map (see module docstring); reads only the observable part of state."""
