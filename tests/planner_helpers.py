"""A one-step bandit with known payouts and a jitted root search, shared by planner tests."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import chex
import jax
import jax.numpy as jnp

from pomcp_jax import rng
from pomcp_jax.search import search


@chex.dataclass(frozen=True)
class ArmState:
    done: jax.Array


@dataclasses.dataclass(frozen=True)
class Bandit:
    """A one-step problem: arm i pays `payout[i]` (plus noise) and ends the episode."""

    name: ClassVar[str] = "bandit"
    payout: tuple[float, ...] = (0.0, 1.0, 3.0, 2.0)
    noise: float = 1.0
    num_observations: ClassVar[int] = 1
    discount: ClassVar[float] = 1.0
    reward_range: ClassVar[float] = 4.0
    max_steps: ClassVar[int] = 1
    signature: ClassVar = None

    @property
    def num_actions(self):
        return len(self.payout)

    @property
    def action_names(self):
        return tuple(f"arm{i}" for i in range(self.num_actions))

    def sample_instance(self, key):
        return ArmState(done=jnp.zeros((), bool))

    def sample_state(self, key, instance):
        return ArmState(done=jnp.zeros((), bool))

    def initial_belief(self, key, instance, n):
        return ArmState(done=jnp.zeros((n,), bool))

    def initial_summary(self, instance):
        return jnp.zeros(())

    def step(self, key, state, action, instance):
        reward = jnp.asarray(self.payout)[action] + self.noise * (rng.uniform(key) - 0.5)
        return ArmState(done=jnp.ones((), bool)), jnp.zeros((), jnp.int32), reward, True

    def obs_likelihood(self, state, action, obs, instance):
        return jnp.ones(())

    def legal_actions(self, state, instance):
        return jnp.ones((self.num_actions,), bool)

    def preferred_actions(self, state, summary, instance):
        return self.legal_actions(state, instance)

    def update_summary(self, summary, state, action, obs, instance):
        return summary

    def summary_from_particles(self, particles, summary, instance):
        return summary

    def sample_from_summary(self, key, summary, state, instance, n):
        return self.initial_belief(key, None, n)

    def features(self, summary, state, instance):
        return {}


def root_search(domain, config, seed=0, particles=None):
    """The tree of one jitted search from the first real step of `seed`'s instance."""
    config = config.validate(domain)
    key = rng.key(seed)
    instance = domain.sample_instance(key)
    state = domain.sample_state(rng.fold_in(key, 1), instance)
    if particles is None:
        particles = domain.initial_belief(rng.fold_in(key, 2), instance, config.num_particles)
    summary = domain.initial_summary(instance)
    return jax.jit(lambda k: search(k, domain, config, instance, particles, state, summary))(
        rng.fold_in(key, 3))
