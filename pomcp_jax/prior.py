"""Knowledge: which actions a node may select, which it suggests, and what rollouts draw from.

This is the only place where the rule prior touches the search: a node's suggested actions
are `rules(features(summary, state)) & legal` when the node lies within the prior's scope
(`PlannerConfig.prior_depth`); how they steer the descent is `pomcp_jax.action_selection`'s.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from pomcp_jax.config import PlannerConfig
from pomcp_jax.domain import Domain, Instance, State, Summary


def allowed_actions(domain: Domain, knowledge: str, state: State, instance: Instance
                    ) -> jax.Array:
    """bool[A]: every action for "pure" knowledge, else the legal ones."""
    if knowledge == "pure":
        return jnp.ones((domain.num_actions,), bool)
    return domain.legal_actions(state, instance)


def suggested_actions(domain: Domain, config: PlannerConfig, state: State,
                      summary: Summary, instance: Instance) -> jax.Array:
    """bool[A]: the actions a new node starts with a prior on (all False without one)."""
    if config.tree_knowledge == "preferred":
        return domain.preferred_actions(state, summary, instance)
    if config.tree_knowledge == "rules":
        rules = config.rules(domain.features(summary, state, instance))
        legal = domain.legal_actions(state, instance)
        # elementwise over the static action axis: then XLA folds the stacks inside both
        # masks into scalars instead of materializing them (see `tree._packed`)
        return jnp.stack([rules[a] & legal[a] for a in range(domain.num_actions)])
    return jnp.zeros((domain.num_actions,), bool)


def node_suggested_actions(domain: Domain, config: PlannerConfig, state: State,
                           summary: Summary | None, instance: Instance, depth: jax.Array
                           ) -> jax.Array:
    """bool[A]: the suggested actions of a new node `depth` (int32[]) edges below the root;
    all False outside the prior's scope."""
    if not config.prior_below_root:
        return jnp.zeros((domain.num_actions,), bool)
    suggested = suggested_actions(domain, config, state, summary, instance)
    if config.prior_depth is None:
        return suggested
    return suggested & (depth <= config.prior_depth)


def rollout_actions(domain: Domain, knowledge: str, state: State, summary: Summary,
                    instance: Instance) -> jax.Array:
    """bool[A]: the set a rollout step draws uniformly from."""
    if knowledge == "preferred":
        return domain.preferred_actions(state, summary, instance)
    return allowed_actions(domain, knowledge, state, instance)
