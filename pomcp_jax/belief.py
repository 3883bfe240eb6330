"""The particle belief: propagate, weight by the real observation, resample, reinvigorate.

An explicit particle filter rather than the original code's reuse of tree particles: every
particle is stepped with the real action, weighted by `Domain.obs_likelihood` of the real
observation, and P particles are drawn by systematic resampling. When every weight is zero
(depletion), the belief is rebuilt from the exact belief summary kept along the real history
(`Domain.sample_from_summary`), so the belief is never empty and never NaN; the episode
counts these events.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from pomcp_jax import rng
from pomcp_jax.domain import Domain, Instance, State, Summary


def systematic_resample(key: rng.Key, weights: jax.Array) -> jax.Array:
    """Indices of P draws proportional to `weights` (float32[P], not all zero). int32[P]."""
    num = weights.shape[0]
    cdf = jnp.cumsum(weights)
    positions = (rng.uniform(key) + jnp.arange(num, dtype=jnp.float32)) * (cdf[-1] / num)
    return jnp.minimum(jnp.searchsorted(cdf, positions, side="right"), num - 1)


def update(key: rng.Key, domain: Domain, instance: Instance, particles: State,
           action: jax.Array, obs: jax.Array, summary: Summary, real_state: State,
           real_done: jax.Array | bool = False) -> tuple[State, jax.Array]:
    """The belief after the real `action` and `obs`.

    Whether the episode ended is observed too: a particle whose transition ends the episode
    where the real one goes on (a simulated battery running dry while the real one did not)
    has weight 0, as has one that goes on where the real episode ended.

    Args:
      particles: State with leading axis P, the belief before the action.
      summary: the exact belief summary *after* the action (for reinvigoration).
      real_state: the real state after the action; only its observable part is read.
      real_done: bool[], whether the real transition ended the episode.

    Returns:
      (particles with leading axis P, depleted: bool[]).
    """
    num = jax.tree_util.tree_leaves(particles)[0].shape[0]
    k_step, k_resample, k_fresh = rng.split(key, 3)
    step_keys = rng.split(k_step, num)
    stepped, _, _, ended = jax.vmap(domain.step, in_axes=(0, 0, None, None))(
        step_keys, particles, action, instance)
    weights = jax.vmap(domain.obs_likelihood, in_axes=(0, None, None, None))(
        stepped, action, obs, instance)
    weights = jnp.where(ended == jnp.asarray(real_done, bool), weights, 0.0)
    depleted = ~(weights.sum() > 0)

    def resample():
        index = systematic_resample(k_resample, weights)
        return jax.tree_util.tree_map(lambda x: x[index], stepped)

    def reinvigorate():
        return domain.sample_from_summary(k_fresh, summary, real_state, instance, num)

    # A real branch on CPU (one lane), a select under vmap: either way only the needed work.
    return jax.lax.cond(depleted, reinvigorate, resample), depleted
