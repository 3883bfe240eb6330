"""How a node picks the action to descend, and the root the action to play.

POMCP's tree policy is UCB1 (`ucb1`). A tree prior (rule or preferred knowledge) marks some
actions of a node as suggested (`Tree.prior_mask`) and changes that policy in one of four
forms, `PlannerConfig.prior_form`:

- "visits", the paper's: the prior is in the statistics. A suggested action starts with
  N(ha) = prior_count pseudo-visits of value prior_value (written by `tree.add_root` and
  `tree.expand`), which UCB1 and the final choice see like real visits.
- "mean": pseudo-visits whose value cannot contradict what the search knows: a suggested
  action counts prior_count extra visits valued at the node's current mean return, in the
  descent only; the statistics, and so the final choice, hold real simulations only.
- "puct": the statistics hold real simulations only and the prior is an exploration bonus
  (AlphaGo's PUCT): `Q(ha) + c * pi(a) * sqrt(N(h) + 1) / (1 + N(ha))` with
  `pi(a) = (1 + prior_count * [a suggested]) / sum over legal b of the same` (for a policy
  network, whose tree keeps `Tree.prior_probs`, pi is its softmax over the legal actions),
  and an unvisited action valued at the node's mean return.
- "unprune", progressive unpruning: the statistics hold real simulations only; until a node
  has been visited prior_count times it descends into its suggested actions alone, then into
  every legal action by UCB1.

A node whose prior suggests nothing is searched by plain UCB1 in every form, so the prior's
scope (`PlannerConfig.prior_depth`) is exactly the set of nodes where the policy differs.
Every form keeps every legal action reachable with a finite bias, so the search still
converges to POMCP's answer as the simulations grow (the paper's soft-guidance argument).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from pomcp_jax import rng
from pomcp_jax.tree import Tree, q_values

PRIOR_FORMS = ("visits", "mean", "puct", "unprune")


def descend_action(key: rng.Key, tree: Tree, node: jax.Array, allowed: jax.Array,
                   exploration: float, prior_form: str, prior_count: float) -> jax.Array:
    """The action the descent takes at `node` (int32[]), by the tree policy of `prior_form`."""
    if prior_form == "puct":
        return puct(key, tree, node, allowed, exploration, prior_count)
    if prior_form == "mean":
        return mean_visits(key, tree, node, allowed, exploration, prior_count)
    if prior_form == "unprune":
        allowed = unpruned(tree, node, allowed, prior_count)
    return ucb1(key, tree, node, allowed, exploration)


def ucb1(key: rng.Key, tree: Tree, node: jax.Array, allowed: jax.Array,
         exploration: float) -> jax.Array:
    """UCB1 over the `allowed` actions (`bool[A]`) of `node`, random tie-breaks.

    Score `V(ha) + c * sqrt(ln(N(h) + 1) / N(ha))`, +inf for N(ha) = 0. Returns int32[].
    """
    log_n = jnp.log(tree.node_visits[node].astype(jnp.float32) + 1.0)
    q, n = q_values(tree, node), tree.visits[node]
    # One scalar per action, ties included: as vectors (`allowed & (score == _max(score))`)
    # XLA builds `allowed` as an array of one-element kernels, and a search runs 2.6x slower.
    score = [jnp.where(allowed[a], _ucb1_score(q[a], n[a], log_n, exploration), -jnp.inf)
             for a in range(n.shape[0])]
    return _pick(key, allowed, score)


def mean_visits(key: rng.Key, tree: Tree, node: jax.Array, allowed: jax.Array,
                exploration: float, count: float) -> jax.Array:
    """UCB1 where each suggested action of `node` has `count` extra visits at the node's
    mean return (the "mean" form of the module docstring). Returns int32[]."""
    n, total, suggested = tree.visits[node], tree.return_sum[node], tree.prior_mask[node]
    actions = range(n.shape[0])
    mean = _mean(n, total)
    log_n = jnp.log(tree.node_visits[node].astype(jnp.float32) + 1.0)
    extra = [jnp.where(suggested[a], count, 0.0) for a in actions]
    score = [jnp.where(allowed[a], _ucb1_score(
        (total[a] + extra[a] * mean) / jnp.maximum(n[a] + extra[a], 1e-9), n[a] + extra[a],
        log_n, exploration), -jnp.inf) for a in actions]
    return _pick(key, allowed, score)


def puct(key: rng.Key, tree: Tree, node: jax.Array, allowed: jax.Array, exploration: float,
         weight: float) -> jax.Array:
    """PUCT over the `allowed` actions of `node` with the prior of the module docstring
    (`weight` = prior_count, or the tree's `prior_probs`); UCB1 where the node suggests
    nothing. Returns int32[]."""
    n, total, suggested = tree.visits[node], tree.return_sum[node], tree.prior_mask[node]
    actions = range(n.shape[0])
    q = q_values(tree, node)
    node_n = tree.node_visits[node].astype(jnp.float32)
    log_n, sqrt_n = jnp.log(node_n + 1.0), jnp.sqrt(node_n + 1.0)
    if tree.prior_probs is None:
        prior = [jnp.where(allowed[a], 1.0 + weight * suggested[a].astype(jnp.float32), 0.0)
                 for a in actions]
    else:
        probs = tree.prior_probs[node]
        prior = [jnp.where(allowed[a], probs[a], 0.0) for a in actions]
    has_prior = functools.reduce(jnp.logical_or, [allowed[a] & suggested[a] for a in actions])
    mean = _mean(n, total)
    scale = exploration * sqrt_n / _sum(prior)
    score = [jnp.where(allowed[a], jnp.where(
        has_prior, jnp.where(n[a] > 0, q[a], mean) + scale * prior[a] / (1.0 + n[a]),
        _ucb1_score(q[a], n[a], log_n, exploration)), -jnp.inf) for a in actions]
    return _pick(key, allowed, score)


def unpruned(tree: Tree, node: jax.Array, allowed: jax.Array, after: float) -> jax.Array:
    """bool[A]: `node`'s suggested allowed actions until N(h) >= `after`, then all allowed
    ones (all of them from the start when none is suggested)."""
    suggested = tree.prior_mask[node]
    actions = range(allowed.shape[0])
    keep = [allowed[a] & suggested[a] for a in actions]
    pruning = functools.reduce(jnp.logical_or, keep) & (tree.node_visits[node] < after)
    return jnp.stack([jnp.where(pruning, keep[a], allowed[a]) for a in actions])


def best_action(key: rng.Key, tree: Tree, allowed: jax.Array) -> jax.Array:
    """The root's greedy action: argmax V(ha) over allowed, visited actions, random ties.

    Falls back to all allowed actions when none was visited (a 1-simulation search with an
    unlucky terminal edge). Returns int32[].
    """
    visited = allowed & (tree.visits[0] > 0)
    candidates = jnp.where(visited.any(), visited, allowed)
    value = jnp.where(candidates, q_values(tree, 0), -jnp.inf)
    return rng.choice(key, candidates & (value == _max(value)))


def _ucb1_score(q: jax.Array, n: jax.Array, log_n: jax.Array, exploration: float
                ) -> jax.Array:
    return jnp.where(n > 0, q + exploration * jnp.sqrt(log_n / jnp.maximum(n, 1e-9)), jnp.inf)


def _pick(key: rng.Key, allowed: jax.Array, score: list[jax.Array]) -> jax.Array:
    """A uniformly random allowed action among those of the highest score."""
    best = functools.reduce(jnp.maximum, score)
    return rng.choice(key, jnp.stack([allowed[a] & (s == best) for a, s in enumerate(score)]))


def _mean(visits: jax.Array, returns: jax.Array) -> jax.Array:
    """The mean return of a node from its edge rows (float32[A] each); 0 before any visit."""
    actions = range(visits.shape[0])
    n, total = _sum([visits[a] for a in actions]), _sum([returns[a] for a in actions])
    return jnp.where(n > 0, total / jnp.maximum(n, 1e-9), 0.0)


def _sum(xs: list[jax.Array]) -> jax.Array:
    return functools.reduce(jnp.add, xs)


def _max(x: jax.Array) -> jax.Array:
    """max of a small static vector as a chain of scalar maxima: inside the simulation loop,
    a reduction is a kernel of its own and splits the UCB step into many (see rng.choice)."""
    return functools.reduce(jnp.maximum, [x[i] for i in range(x.shape[0])])
