"""The search tree as preallocated arrays (mctx's layout with an observation axis).

Node 0 is the root; each simulation adds at most one node, so a tree for S simulations has
capacity S + 1 and can never overflow. Edge statistics are indexed `[node, action]`, the
child table `[node, action, observation]` (-1 = no child yet). All functions here take a
single, unbatched tree; vmap them for a batch of searches.
"""

from __future__ import annotations

import functools

import chex
import jax
import jax.numpy as jnp

UNVISITED = -1


@chex.dataclass(frozen=True)
class Tree:
    """One search tree. N = capacity, A = actions, O = observations.

    Attributes:
      visits: float32[N, A] N(ha), prior pseudo-counts included.
      return_sum: float32[N, A] the sum of the returns of (h, a), prior pseudo-returns
        included; V(ha) = return_sum / visits (see `q_values`). Sums rather than means keep
        the backup a pure scatter-add, which XLA does in place.
      node_visits: int32[N] N(h), the simulations that passed through node h.
      children: int32[N, A, O] child node index, or -1.
      prior_mask: bool[N, A] the actions the node's prior suggested.
      num_nodes: int32[] nodes in use.
      prior_probs: float32[N, A] the prior's pi of each node (a policy network's softmax
        under PUCT), or None for priors that are a set only.
    """

    visits: jax.Array
    return_sum: jax.Array
    node_visits: jax.Array
    children: jax.Array
    prior_mask: jax.Array
    num_nodes: jax.Array
    prior_probs: jax.Array | None = None


def empty_tree(capacity: int, num_actions: int, num_observations: int,
               with_probs: bool = False) -> Tree:
    """A tree with no nodes; `add_root` creates the root. `with_probs`: keep `prior_probs`."""
    return Tree(
        visits=jnp.zeros((capacity, num_actions), jnp.float32),
        return_sum=jnp.zeros((capacity, num_actions), jnp.float32),
        node_visits=jnp.zeros((capacity,), jnp.int32),
        children=jnp.full((capacity, num_actions, num_observations), UNVISITED, jnp.int32),
        prior_mask=jnp.zeros((capacity, num_actions), bool),
        num_nodes=jnp.zeros((), jnp.int32),
        prior_probs=(jnp.zeros((capacity, num_actions), jnp.float32) if with_probs
                     else None),
    )


def add_root(tree: Tree, prior_mask: jax.Array, prior_count: float, prior_value: float,
             prior_probs: jax.Array | None = None) -> Tree:
    """Creates node 0, whose suggested actions (`bool[A]`) start at (count, value), with
    the prior's pi (`float32[A]`) when the tree keeps one."""
    mask = _packed(prior_mask)
    visits, return_sum = _prior_stats(mask, prior_count, prior_value)
    return tree.replace(
        visits=tree.visits.at[0].set(visits),
        return_sum=tree.return_sum.at[0].set(return_sum),
        prior_mask=tree.prior_mask.at[0].set(mask),
        num_nodes=jnp.ones((), jnp.int32),
        prior_probs=_probs_row(tree.prior_probs, 0, prior_probs, True),
    )


def expand(tree: Tree, parent: jax.Array, action: jax.Array, obs: jax.Array,
           prior_mask: jax.Array, prior_count: float, prior_value: float,
           do: jax.Array, prior_probs: jax.Array | None = None) -> Tree:
    """Adds the child of edge (parent, action, obs) when `do` (bool[]) holds, with the
    prior's pi (`float32[A]`) when the tree keeps one.

    Only O(A * O) entries are touched either way, so the cost under vmap stays constant: the
    next free row is rewritten as `where(do, prior row, 0)`: a free row is still all zeros
    (only `expand` writes rows past the root, and only the one it then takes), so nothing
    has to read it first. (The data dependency on `do` also keeps XLA from hoisting the write
    above the descent that reads the tree, which would force a copy of the edge arrays.)
    The count and return rows are made from the mask row read back after its write: from
    `prior_mask` itself, XLA evaluates the rules once in each of the three row writes.
    """
    node = tree.num_nodes
    masks = tree.prior_mask.at[node].set(jnp.where(do, _packed(prior_mask), False))
    visits, return_sum = _prior_stats(masks[node], prior_count, prior_value)
    old_child = tree.children[parent, action, obs]
    return tree.replace(
        visits=tree.visits.at[node].set(visits),
        return_sum=tree.return_sum.at[node].set(return_sum),
        prior_mask=masks,
        children=tree.children.at[parent, action, obs].set(jnp.where(do, node, old_child)),
        num_nodes=node + do.astype(jnp.int32),
        prior_probs=_probs_row(tree.prior_probs, node, prior_probs, do),
    )


def _probs_row(table: jax.Array | None, node: jax.Array, probs: jax.Array | None,
               do: jax.Array) -> jax.Array | None:
    """`table` (float32[N, A] or None) with row `node` set to `probs` where `do`; a row
    without probabilities stays 0 (a free row is all zeros, as in `expand`)."""
    if table is None or probs is None:
        return table
    return table.at[node].set(jnp.where(do, probs, 0.0).astype(jnp.float32))


def _prior_stats(mask: jax.Array, prior_count: float, prior_value: float
                 ) -> tuple[jax.Array, jax.Array]:
    """(visits, return_sum) rows, `float32[A]` each, of a node whose prior suggests `mask`."""
    return (jnp.where(mask, prior_count, 0.0).astype(jnp.float32),
            jnp.where(mask, prior_count * prior_value, 0.0).astype(jnp.float32))


def _packed(prior_mask: jax.Array) -> jax.Array:
    """`prior_mask` (bool[A]) through bit-packed scalars, 32 actions per word.

    A mask built from per-action scalars (a rule program, a legal test) is a `stack`, which
    XLA:CPU computes as one kernel per element plus a concatenate; the packed scalar and its
    unpacking over an iota fuse into the row write (measured at 2^12 with the paper's
    rules, kernel by kernel: 1.70x plain POMCP unpacked, 1.11-1.14x packed).
    """
    num = prior_mask.shape[0]
    words = []
    for start in range(0, num, 32):
        width = min(32, num - start)
        bits = functools.reduce(jnp.bitwise_or, [
            jnp.where(prior_mask[start + a], jnp.uint32(1 << a), jnp.uint32(0))
            for a in range(width)])
        words.append((bits >> jnp.arange(width, dtype=jnp.uint32)) & 1 == 1)
    return words[0] if len(words) == 1 else jnp.concatenate(words)


def q_values(tree: Tree, node: jax.Array) -> jax.Array:
    """V(ha) of `node`'s actions, 0 for unvisited ones. float32[A]."""
    n = tree.visits[node]
    return jnp.where(n > 0, tree.return_sum[node] / jnp.maximum(n, 1e-9), 0.0)


def with_pending(tree: Tree, pending: jax.Array, node: jax.Array) -> Tree:
    """A one-node tree: `node`'s row with its pending descents counted as visits.

    The virtual loss of batched simulations (`search.simulate_batch`): each descent not yet
    backed up counts as a visit of the edge it took, at the edge's current mean value, so
    the exploration bonus of that edge and of its node shrinks while V(ha) stays what the
    search knows (the unobserved-samples count of Liu et al., 2020). A loss valued at a
    fixed bad return would need a scale per domain; this one needs none.

    Args:
      pending: float32[N, A] the descents taken through each edge and not yet backed up.

    Returns:
      A Tree of capacity 1 whose node 0 is the view of `node`, for the tree policy.
    """
    n, extra = tree.visits[node], pending[node]
    return Tree(
        visits=(n + extra)[None],
        return_sum=(tree.return_sum[node] + extra * q_values(tree, node))[None],
        node_visits=(tree.node_visits[node] + _row_sum(extra).astype(jnp.int32))[None],
        children=tree.children[node][None],
        prior_mask=tree.prior_mask[node][None],
        num_nodes=jnp.ones((), jnp.int32),
    )


def _row_sum(row: jax.Array) -> jax.Array:
    """The sum of a small static vector as a chain of scalar adds: inside a loop, a reduction
    is a kernel of its own and keeps XLA:CPU from compiling the loop whole."""
    return functools.reduce(jnp.add, [row[i] for i in range(row.shape[0])])


def add_pending(pending: jax.Array, nodes: jax.Array, actions: jax.Array, length: jax.Array,
                amount: float) -> jax.Array:
    """`pending` (float32[N, A]) plus `amount` on each of the `length` used edges of a path
    (`nodes`, `actions`: int32[D]).

    A loop of scalar adds, as `backup`'s: XLA:CPU compiles a loop that holds a scatter as
    per-iteration kernels, and one scatter over the path made a batched search 7x slower.
    """
    def add(d, p):
        return p.at[nodes[d], actions[d]].add(amount)

    return jax.lax.fori_loop(0, length, add, pending)


def backup(tree: Tree, nodes: jax.Array, actions: jax.Array, rewards: jax.Array,
           length: jax.Array, leaf_return: jax.Array, discount: float) -> Tree:
    """Adds one simulation's discounted returns to the edges of its path.

    A loop over the `length` used edges, each adding in place (a scatter over all D entries,
    and the returns of all D, cost 4-5x more at the paths of a 2^12 search; sums rather
    than means keep each update an add, which XLA does without copying the edge arrays).

    Args:
      nodes, actions: int32[D] the path's (node, action) pairs; entries >= length are unused.
      rewards: float32[D] the reward received on each path edge.
      length: int32[] number of path edges.
      leaf_return: float32[] the discounted return of the rollout after the last edge.
    """
    @jax.custom_batching.custom_vmap
    def add_path(tree, nodes, actions, rewards, length, leaf_return):
        tails = _discounted_tails(rewards, length, discount)

        def add(d, t: Tree) -> Tree:
            node, action = nodes[d], actions[d]
            g = _return_at(tails, d, length, leaf_return, discount)
            return t.replace(visits=t.visits.at[node, action].add(1.0),
                             return_sum=t.return_sum.at[node, action].add(g),
                             node_visits=t.node_visits.at[node].add(1))

        return jax.lax.fori_loop(0, length, add, tree)

    # Batched, a loop whose length differs per lane would rewrite every lane's whole tree at
    # each step; a scatter over all D entries (the unused ones dropped) stays in place.
    @add_path.def_vmap
    def add_paths(axis_size, in_batched, *args):
        in_axes = [jax.tree_util.tree_map(lambda b: 0 if b else None, b) for b in in_batched]
        out = jax.vmap(_scatter_path(discount), in_axes=in_axes)(*args)
        return out, jax.tree_util.tree_map(lambda _: True, out)

    return add_path(tree, nodes, actions, rewards, length, leaf_return)


def _scatter_path(discount: float):
    """`backup` as one scatter-add per array over all D path entries (for batched trees)."""
    def add(tree: Tree, nodes, actions, rewards, length, leaf_return) -> Tree:
        returns = discounted_returns(rewards, length, leaf_return, discount)
        rows = jnp.where(jnp.arange(nodes.shape[0]) < length, nodes, tree.visits.shape[0])
        return tree.replace(
            visits=tree.visits.at[rows, actions].add(1.0, mode="drop"),
            return_sum=tree.return_sum.at[rows, actions].add(returns, mode="drop"),
            node_visits=tree.node_visits.at[rows].add(1, mode="drop"))
    return add


def discounted_returns(rewards: jax.Array, length: jax.Array, leaf_return: jax.Array,
                       discount: float) -> jax.Array:
    """G[d] = sum_{k >= d} discount^(k-d) rewards[k] + discount^(length-d) leaf_return.

    `rewards`: float32[D]; entries from `length` on are ignored. Returns float32[D] (entries
    >= length are meaningless): the values `backup` adds, computed the same way.
    """
    tails = _discounted_tails(rewards, length, discount)
    depths = jnp.arange(rewards.shape[0])
    return jax.vmap(lambda d: _return_at(tails, d, length, leaf_return, discount))(depths)


def _discounted_tails(rewards: jax.Array, length: jax.Array, discount: float) -> jax.Array:
    """float32[D]: sum_{k >= d, k < length} discount^k rewards[k], a reverse cumulative sum
    (exact enough for the horizons used here: discount^D stays far from float32 underflow)."""
    depth = jnp.arange(rewards.shape[0])
    scaled = jnp.where(depth < length, rewards, 0.0) * _powers(rewards.shape[0], discount)
    return jnp.cumsum(scaled[::-1])[::-1]


def _return_at(tails: jax.Array, d: jax.Array, length: jax.Array, leaf_return: jax.Array,
               discount: float) -> jax.Array:
    """G[d] (float32[]) from the tails of `_discounted_tails`.

    The product by the constant reciprocal, and the order of the terms, are those of the
    vectorized form over the whole path: the trees pinned by tests/test_golden.py and the
    returns quoted in docs/ were computed this way, and another order moves their last bits.
    """
    gamma = jnp.float32(discount)
    leaf = leaf_return * gamma ** (length.astype(jnp.float32) - d.astype(jnp.float32))
    return leaf + tails[d] * (1.0 / _powers(tails.shape[0], discount))[d]


def _powers(n: int, discount: float) -> jax.Array:
    """float32[n]: discount^d (a constant after compilation)."""
    return jnp.float32(discount) ** jnp.arange(n, dtype=jnp.float32)
