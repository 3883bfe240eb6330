"""Knowledge: which actions a node may select, which it suggests, and what rollouts draw from.

This is the only place where a learned prior touches the search: a node's suggested actions
are `rules(features(summary, state)) & legal`, or a policy network's suggested set of its
`features(summary, state)` (with its distribution `prior_probabilities` for PUCT), when the
node lies within the prior's scope (`PlannerConfig.prior_depth`); how they steer the descent
is `pomcp_jax.action_selection`'s.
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
    if config.tree_knowledge == "policy":
        legal = domain.legal_actions(state, instance)
        probs = config.policy.probabilities(domain.features(summary, state, instance), legal)
        return config.policy.suggested(probs, legal)
    return jnp.zeros((domain.num_actions,), bool)


def prior_probabilities(domain: Domain, config: PlannerConfig, state: State,
                        summary: Summary | None, instance: Instance) -> jax.Array | None:
    """float32[A]: the policy's pi over the legal actions of a new node, for the trees that
    keep one (`PlannerConfig.prior_probabilities`), else None. The network is the one
    `suggested_actions` evaluates on the same inputs, which XLA computes once for both."""
    if not config.prior_probabilities or summary is None:
        return None
    legal = domain.legal_actions(state, instance)
    return config.policy.probabilities(domain.features(summary, state, instance), legal)


def node_prior(domain: Domain, config: PlannerConfig, state: State, summary: Summary | None,
               instance: Instance, depth: jax.Array) -> tuple[jax.Array, jax.Array | None]:
    """(bool[A] suggested actions, float32[A] pi or None) of a new node `depth` (int32[])
    edges below the root: `suggested_actions` and `prior_probabilities` inside the prior's
    scope, no suggestion outside it.

    Outside the scope a node's pi is never read (a node that suggests nothing is searched
    by UCB1), so there neither the rules nor the network are evaluated: with `prior_depth`
    d, the prior costs only at the nodes up to depth d (a conditional, which XLA runs as a
    branch on CPU).
    """
    def inside(_):
        return (suggested_actions(domain, config, state, summary, instance),
                prior_probabilities(domain, config, state, summary, instance))

    if not config.prior_below_root:
        return jnp.zeros((domain.num_actions,), bool), None
    if config.prior_depth is None:
        return inside(None)
    outside = jax.tree_util.tree_map(lambda x: jnp.zeros(x.shape, x.dtype),
                                     jax.eval_shape(inside, None))
    return jax.lax.cond(depth <= config.prior_depth, inside, lambda _: outside, None)


def rollout_actions(domain: Domain, knowledge: str, state: State, summary: Summary,
                    instance: Instance) -> jax.Array:
    """bool[A]: the set a rollout step draws uniformly from."""
    if knowledge == "preferred":
        return domain.preferred_actions(state, summary, instance)
    return allowed_actions(domain, knowledge, state, instance)
