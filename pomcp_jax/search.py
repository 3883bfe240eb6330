"""One POMCP search (Silver & Veness 2010) from a particle belief, as one jitted loop.

Each simulation samples a particle, descends the tree by UCB1 until it leaves it (a new
(action, observation) edge, a terminal step or the depth horizon), adds one node, rolls out
with the rollout knowledge, and backs the discounted return up the path. When the knowledge
needs beliefs below the root, every node keeps its belief summary (`Domain.update_summary` of
its parent's), so a new node computes its features and prior without a particle set of its own.

With `PlannerConfig.sim_batch` K > 1 the simulations run K at a time within the one tree: K
descents one after another, each expanding its leaf at once and leaving a virtual loss on its
path (`tree.with_pending`) so the next ones spread over the tree, then the K rollouts vmapped
and the K backups. The rollouts, the bulk of a simulation, are then one batched computation,
which is what an accelerator needs to be worth using for a single tree.
"""

from __future__ import annotations

import functools

import chex
import jax
import jax.numpy as jnp

from pomcp_jax import prior, rng
from pomcp_jax.action_selection import descend_action
from pomcp_jax.config import PlannerConfig
from pomcp_jax.domain import Domain, Instance, State, Summary
from pomcp_jax.tree import (
    UNVISITED,
    Tree,
    add_pending,
    add_root,
    backup,
    empty_tree,
    expand,
    with_pending,
)


@chex.dataclass(frozen=True)
class _Descent:
    # Carried unchanged: closed over, XLA would copy them every simulation.
    tree: Tree
    summaries: Summary | None  # leading axis N: the belief summary of each node
    pending: jax.Array | None  # float32[N, A] descents not yet backed up (sim_batch > 1)
    state: State
    parent_state: State  # the state the last edge was taken from
    node: jax.Array  # the node whose edge was taken last
    action: jax.Array
    obs: jax.Array
    child: jax.Array  # children[node, action, obs] after the step (-1: a new edge)
    done: jax.Array
    depth: jax.Array  # edges taken
    nodes: jax.Array  # int32[D]
    actions: jax.Array  # int32[D]
    rewards: jax.Array  # float32[D]
    keys: jax.Array  # uint32[2, 2]: the (select, step) keys of the next edge


def search(key: rng.Key, domain: Domain, config: PlannerConfig, instance: Instance,
           particles: State, root_state: State, root_summary: Summary) -> Tree:
    """Runs `config.num_simulations` simulations from the belief `particles`.

    Args:
      key: uint32[2].
      domain, config: static; `config` must come from `PlannerConfig.validate(domain)`.
      instance: the scenario (unbatched).
      particles: the root belief, a State with leading axis P.
      root_state: a state whose observable part is the real one (legal actions, features).
      root_summary: the belief summary at the root.

    Returns:
      The tree (capacity num_simulations + 1), root at node 0.
    """
    capacity = config.num_simulations + 1
    tree = empty_tree(capacity, domain.num_actions, domain.num_observations,
                      config.prior_probabilities)
    root_prior = prior.suggested_actions(domain, config, root_state, root_summary, instance)
    root_probs = prior.prior_probabilities(domain, config, root_state, root_summary, instance)
    tree = add_root(tree, root_prior, *config.pseudo_visits, root_probs)
    summaries = None
    if config.needs_node_summaries:
        summaries = jax.tree_util.tree_map(
            lambda x: jnp.zeros((capacity,) + x.shape, x.dtype).at[0].set(x), root_summary)

    batch = config.sim_batch
    if batch == 1:
        def one(i, carry):
            return simulate(rng.fold_in(key, i), *carry, domain, config, instance, particles)

        return jax.lax.fori_loop(0, config.num_simulations, one, (tree, summaries))[0]

    def several(i, carry):
        return simulate_batch(key, i * batch, *carry, domain, config, instance, particles)

    pending = jnp.zeros_like(tree.visits)
    return jax.lax.fori_loop(0, config.num_simulations // batch, several,
                             (tree, summaries, pending))[0]


def simulate(key: rng.Key, tree: Tree, summaries: Summary | None, domain: Domain,
             config: PlannerConfig, instance: Instance, particles: State
             ) -> tuple[Tree, Summary | None]:
    """One simulation: descend, expand one node, roll out, back up. Unbatched tree.

    `summaries` (leading axis = tree capacity) holds each node's belief summary, or is None
    when neither the tree nor the rollout knowledge needs one.
    """
    k_pick, k_tree, k_roll = rng.split(key, 3)
    tree, summaries, leaf, summary, skip = _descend_and_expand(
        k_pick, k_tree, tree, summaries, None, domain, config, instance, particles)
    # Never true (visit counts are >= 0), but read after the expansion: so the new node's
    # prior, which reads the leaf state, is computed before the rollout updates that state
    # in place; otherwise XLA copies the leaf state for the rollout every simulation.
    after_expansion = jnp.isnan(tree.visits[leaf.tree.num_nodes, 0])
    leaf_return = rollout(k_roll, domain, config, instance, leaf.state, summary, leaf.depth,
                          skip | after_expansion)
    tree = backup(tree, leaf.nodes, leaf.actions, leaf.rewards, leaf.depth, leaf_return,
                  domain.discount)
    return tree, summaries


def simulate_batch(key: rng.Key, first: jax.Array, tree: Tree, summaries: Summary | None,
                   pending: jax.Array, domain: Domain, config: PlannerConfig,
                   instance: Instance, particles: State
                   ) -> tuple[Tree, Summary | None, jax.Array]:
    """Simulations first .. first + K - 1 (K = config.sim_batch) of one unbatched tree.

    The K descents run one after another: each expands its own leaf before the next starts,
    so no edge gets two nodes and a later descent that takes the same edge goes on below it,
    and each adds its path to `pending` (float32[N, A], all zeros between calls), the virtual
    loss the later descents see. Then the K rollouts run vmapped and the K paths are backed
    up, which empties `pending` again. Returns (tree, summaries, pending).
    """
    def descend_one(carry, j):
        tree, summaries, pending = carry
        k_pick, k_tree, k_roll = rng.split(rng.fold_in(key, first + j), 3)
        tree, summaries, leaf, summary, skip = _descend_and_expand(
            k_pick, k_tree, tree, summaries, pending, domain, config, instance, particles)
        pending = add_pending(pending, leaf.nodes, leaf.actions, leaf.depth, 1.0)
        path = (leaf.nodes, leaf.actions, leaf.rewards, leaf.depth)
        return (tree, summaries, pending), (k_roll, leaf.state, summary, skip, path)

    (tree, summaries, pending), (k_roll, states, leaf_summaries, skip, paths) = jax.lax.scan(
        descend_one, (tree, summaries, pending), jnp.arange(config.sim_batch))
    nodes, actions, rewards, depths = paths
    roll = functools.partial(rollout, domain=domain, config=config, instance=instance)
    returns = jax.vmap(lambda k, s, m, d, x: roll(k, state=s, summary=m, depth=d, skip=x))(
        k_roll, states, leaf_summaries, depths, skip)

    def back(j, c):
        tree, pending = c
        tree = backup(tree, nodes[j], actions[j], rewards[j], depths[j], returns[j],
                      domain.discount)
        return tree, add_pending(pending, nodes[j], actions[j], depths[j], -1.0)

    tree, pending = jax.lax.fori_loop(0, config.sim_batch, back, (tree, pending))
    return tree, summaries, pending


def _descend_and_expand(k_pick: rng.Key, k_tree: rng.Key, tree: Tree,
                        summaries: Summary | None, pending: jax.Array | None, domain: Domain,
                        config: PlannerConfig, instance: Instance, particles: State
                        ) -> tuple[Tree, Summary | None, _Descent, Summary | None, jax.Array]:
    """Samples a particle, descends by the tree policy and adds the leaf's node.

    `pending` (float32[N, A] or None): the virtual loss of descents not yet backed up.
    Returns (tree, summaries, the leaf, its belief summary (None unless summaries are kept),
    whether the rollout is skipped: a terminal leaf, or one at an edge that already had a
    node (the depth horizon)).
    """
    num_particles = jax.tree_util.tree_leaves(particles)[0].shape[0]
    pick = rng.randint(k_pick, 0, num_particles)
    state = jax.tree_util.tree_map(lambda x: x[pick], particles)
    depth_limit = config.max_depth
    zero = jnp.zeros((), jnp.int32)

    start = _Descent(
        tree=tree, summaries=summaries, pending=pending, state=state, parent_state=state,
        node=zero, action=zero, obs=zero, child=zero, done=jnp.zeros((), bool), depth=zero,
        nodes=jnp.zeros((depth_limit,), jnp.int32),
        actions=jnp.zeros((depth_limit,), jnp.int32),
        rewards=jnp.zeros((depth_limit,), jnp.float32), keys=_step_keys(k_tree, zero),
    )

    def descending(d: _Descent) -> jax.Array:
        return (d.depth == 0) | ((d.child != UNVISITED) & ~d.done & (d.depth < depth_limit))

    def descend(d: _Descent) -> _Descent:
        node = jnp.where(d.depth == 0, 0, d.child)
        allowed = prior.allowed_actions(domain, config.tree_knowledge, d.state, instance)
        if d.pending is None:
            view, row = d.tree, node
        else:
            view, row = with_pending(d.tree, d.pending, node), 0
        action = descend_action(d.keys[0], view, row, allowed, config.exploration,
                                config.prior_form, config.prior_count)
        state, obs, reward, done = domain.step(d.keys[1], d.state, action, instance)
        return _Descent(
            tree=d.tree, summaries=d.summaries, pending=d.pending, state=state,
            parent_state=d.state, node=node, action=action, obs=obs,
            child=d.tree.children[node, action, obs], done=done, depth=d.depth + 1,
            nodes=d.nodes.at[d.depth].set(node), actions=d.actions.at[d.depth].set(action),
            rewards=d.rewards.at[d.depth].set(reward), keys=_step_keys(k_tree, d.depth + 1),
        )

    leaf = jax.lax.while_loop(descending, descend, start)
    tree, summaries, summary = leaf.tree, leaf.summaries, None
    is_new = leaf.child == UNVISITED
    if summaries is not None:
        summaries, summary = _add_summary(domain, instance, leaf)
    leaf_prior, leaf_probs = prior.node_prior(domain, config, leaf.state, summary, instance,
                                              leaf.depth)
    tree = expand(tree, leaf.node, leaf.action, leaf.obs, leaf_prior, *config.pseudo_visits,
                  is_new, leaf_probs)
    return tree, summaries, leaf, summary, leaf.done | ~is_new


def _step_keys(key: rng.Key, depth: jax.Array) -> jax.Array:
    """uint32[2, 2]: the (choice, transition) keys of the step at `depth`.

    The descent and the rollout derive them one step ahead and carry them: they depend on
    the depth only, so the hash chain runs beside the current step instead of in front of
    it (rollouts 1.5x faster).
    """
    return rng.split(rng.fold_in(key, depth))


def _add_summary(domain: Domain, instance: Instance, leaf: _Descent
                 ) -> tuple[Summary, Summary]:
    """(summaries with the row of the node `expand` may add written, the leaf's summary).

    The new row is its parent's summary updated by the last edge. The leaf's summary is read
    back from the written table rather than taken from the update: then nothing reads the
    old table after the write, and XLA writes the row in place instead of copying the table
    every simulation (the copy, or updating a summary at every descent step, makes the rule
    prior cost 1.4x plain POMCP).
    """
    row = leaf.tree.num_nodes  # the row `expand` fills
    parent = jax.tree_util.tree_map(lambda t: t[leaf.node], leaf.summaries)
    new = domain.update_summary(parent, leaf.parent_state, leaf.action, leaf.obs, instance)
    # Written even when no node is added: the row is then free, and nothing reads a free
    # row before the expansion that takes it writes it again.
    summaries = jax.tree_util.tree_map(lambda t, x: t.at[row].set(x), leaf.summaries, new)
    # Read at the index a read clamps `row` to, which XLA cannot prove equal to `row`: a
    # read at `row` itself it folds into (the old table, `new`), and where a consumer of the
    # leaf's summary compares rocks (`best_guess` for a policy network) it then copies the
    # table every simulation after all (a network prior 2.0x plain POMCP instead of 1.2x).
    back = jnp.minimum(row, jax.tree_util.tree_leaves(summaries)[0].shape[0] - 1)
    return summaries, jax.tree_util.tree_map(lambda t: t[back], summaries)


def rollout(key: rng.Key, domain: Domain, config: PlannerConfig, instance: Instance,
            state: State, summary: Summary | None, depth: jax.Array, skip: jax.Array
            ) -> jax.Array:
    """Discounted return of a rollout from `state` at `depth` to the horizon (0 if skip).

    `summary` is the belief summary at `state` (None unless the rollout knowledge needs it).
    """
    track_summary = config.rollout_knowledge == "preferred"

    def running(c):
        _, _, depth, done, _, _, _ = c
        return ~done & (depth < config.max_depth)

    def step(c):
        state, summary, depth, done, ret, weight, keys = c
        mask = prior.rollout_actions(domain, config.rollout_knowledge, state, summary,
                                     instance)
        action = rng.choice(keys[0], mask)
        next_state, obs, reward, done = domain.step(keys[1], state, action, instance)
        if track_summary:
            summary = domain.update_summary(summary, state, action, obs, instance)
        return (next_state, summary, depth + 1, done, ret + weight * reward,
                weight * domain.discount, _step_keys(key, depth + 1))

    init = (state, summary, depth, skip, jnp.zeros((), jnp.float32),
            jnp.ones((), jnp.float32), _step_keys(key, depth))
    return jax.lax.while_loop(running, step, init)[4]
