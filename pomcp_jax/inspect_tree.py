"""One real step's search tree, as a JSON-ready dict and as Graphviz DOT, for reading by eye.

`step_tree` recomputes the tree a planner built at one step of one episode (the episode's
keys and belief, as `episode.run_episode` derives them, replayed with `pomcp_jax.planner`);
`tree_dict` turns a tree into nested plain data, cut to a depth and to the most visited
children so that files stay small;
`tree_dot` draws that dict as pomdp-py's TreeDebugger does: a box per belief node (history h),
an ellipse per action edge (h, a), and an arrow per observation branch to the next node.

Numbers are the tree's own: an edge's visits and Q are what UCB and the final choice read,
so under the "visits" prior form they include the prior's pseudo-visits (`prior_visits` in the
dict says how many a suggested edge started with). A node's visits are the simulations that
passed through it: the root's equal the number of simulations.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from pomcp_jax import planner, rng
from pomcp_jax.config import PlannerConfig
from pomcp_jax.domain import Domain
from pomcp_jax.episode import episode_key, sample_instances
from pomcp_jax.tree import UNVISITED, Tree, q_values


def step_tree(domain: Domain, config: PlannerConfig, *, seed: int, episode: int = 0,
              step: int = 0, actions: Sequence[int] | None = None) -> tuple[Tree, int]:
    """The tree searched at real step `step` of episode `episode` of a run seeded `seed`.

    The episode is replayed step by step (`pomcp_jax.planner`) with the keys, instance and
    initial belief `episode.run_episode` derives for it. Each step before `step` takes the
    action given in `actions` (e.g. a recorded episode's, so that the belief follows that
    episode exactly) or, where `actions` is None or too short, plans it again. The tree is
    computed outside the whole-episode function, so it is the episode's tree up to XLA's
    rounding; the returned action (the one the planner picks from it) shows whether the two
    agree.

    Returns:
      (the unbatched tree as numpy arrays, root at node 0; the action chosen from it).
    """
    if not 0 <= step < domain.max_steps:
        raise ValueError(f"step {step}: episodes have steps 0..{domain.max_steps - 1}")
    config = config.validate(domain)
    seed_key = rng.key(seed)
    instance = jax.tree_util.tree_map(
        lambda x: x[0], sample_instances(domain, seed_key, jnp.asarray([episode], jnp.int32)))
    k_state, k_belief, k_run = rng.split(episode_key(seed_key, episode), 3)
    state = domain.sample_state(k_state, instance)
    belief = planner.initial_belief(k_belief, domain, config, instance)
    for t in range(step + 1):
        # run_episode's (search, act, step, update) keys; `plan` splits its key in two, and
        # split(k, 2) is the first two of split(k, 4)
        k_step_t = rng.fold_in(k_run, t)
        _, _, k_step, k_update = rng.split(k_step_t, 4)
        decision = planner.plan(k_step_t, domain, config, instance, belief, state)
        if t == step:
            return (jax.tree_util.tree_map(np.asarray, decision.tree),
                    int(decision.action))
        action = decision.action
        if actions is not None and t < len(actions):
            action = jnp.asarray(actions[t], jnp.int32)
        next_state, obs, _, done = _world_step(domain, k_step, state, action, instance)
        belief, _ = planner.update_belief(k_update, domain, instance, belief, state, action,
                                          obs, next_state)
        state = next_state
        if bool(done):
            raise ValueError(f"episode {episode} ends after {t + 1} steps: no step {step}")
    raise AssertionError("unreachable")


@functools.partial(jax.jit, static_argnums=0)
def _world_step(domain: Domain, key, state, action, instance):
    return domain.step(key, state, action, instance)


def action_atoms(domain: Domain) -> tuple[str, ...]:
    """Each action's name as the domain's ASP action atom (`check(2)`, `sample`), or its
    `action_names` entry where the domain has no atom for it (or no signature)."""
    names = list(domain.action_names)
    named = set()
    for atom in () if domain.signature is None else domain.signature.actions:
        if atom.offset_arg:
            for a in range(atom.action, domain.num_actions):
                if domain.action_names[a].rstrip("0123456789") == atom.name:
                    names[a] = f"{atom.name}({a - atom.action})"
                    named.add(a)
        elif atom.action not in named:  # the first atom of an action names it (east, not exit)
            names[atom.action] = atom.name
            named.add(atom.action)
    return tuple(names)


def tree_dict(tree: Tree, action_names: Sequence[str], *, max_depth: int = 2,
              top_k: int = 3, prior_visits: float = 0.0) -> dict:
    """A JSON-ready view of an unbatched `tree`, from the root down to `max_depth` edges.

    At each node the `top_k` most visited actions are kept, and under each the `top_k` most
    visited observation branches; what is cut is counted (`hidden_actions`,
    `hidden_branches`). Node entries are listed in breadth-first order, root first.

    Args:
      tree: one search's tree (arrays `[N, A]`, `[N]`, `[N, A, O]`; numpy or JAX).
      action_names: str[A], the edge labels (e.g. `action_atoms(domain)`).
      prior_visits: the pseudo-visits a suggested edge starts with (`PlannerConfig.
        pseudo_visits[0]`), recorded so that a reader can tell them from simulations.

    Returns:
      {"num_simulations", "num_nodes", "max_depth", "top_k", "prior_visits", "nodes": [{"id",
      "depth", "visits", "value", "hidden_actions", "actions": [{"action", "name",
      "visits", "q", "prior", "hidden_branches", "children": [{"observation", "node",
      "visits"}]}]}]}; "value" is the node's mean return over its edges (0 before a visit),
      "prior" whether the node's prior suggested the action.
    """
    t = jax.tree_util.tree_map(np.asarray, tree)
    num_actions = t.visits.shape[1]
    if len(action_names) != num_actions:
        raise ValueError(f"{len(action_names)} action names for a tree of {num_actions} "
                         "actions")
    nodes, frontier = [], [(0, 0)]
    while frontier:
        node, depth = frontier.pop(0)
        entry = _node_entry(t, node, depth, action_names, top_k, depth < max_depth)
        nodes.append(entry)
        frontier += [(c["node"], depth + 1) for a in entry["actions"] for c in a["children"]]
    return {"num_simulations": int(t.node_visits[0]), "num_nodes": int(t.num_nodes),
            "max_depth": max_depth, "top_k": top_k, "prior_visits": float(prior_visits),
            "nodes": nodes}


def _node_entry(t: Tree, node: int, depth: int, action_names: Sequence[str], top_k: int,
                expand: bool) -> dict:
    """One node of `tree_dict`, with its kept actions and branches when `expand`."""
    visits, returns = t.visits[node], t.return_sum[node]
    total = float(visits.sum())
    value = float(returns.sum()) / total if total > 0 else 0.0
    q = np.asarray(q_values(t, node))
    visited = [a for a in np.argsort(-visits, kind="stable") if visits[a] > 0]
    kept = visited[:top_k] if expand else []
    edges = []
    for a in kept:
        branches = t.children[node, a]
        present = [o for o in np.argsort(-t.node_visits[np.maximum(branches, 0)],
                                         kind="stable") if branches[o] != UNVISITED]
        edges.append({
            "action": int(a), "name": action_names[a], "visits": _short(visits[a]),
            "q": _short(q[a]), "prior": bool(t.prior_mask[node, a]),
            "hidden_branches": max(len(present) - top_k, 0),
            "children": [{"observation": int(o), "node": int(branches[o]),
                          "visits": int(t.node_visits[branches[o]])}
                         for o in present[:top_k]],
        })
    return {"id": node, "depth": depth, "visits": int(t.node_visits[node]), "value": _short(value),
            "hidden_actions": len(visited) - len(kept), "actions": edges}


def _short(x) -> float:
    """`x` to 7 significant digits, float32's precision (shorter JSON, nothing lost)."""
    return float(f"{float(x):.7g}")


def tree_dot(doc: dict, title: str | None = None) -> str:
    """Graphviz DOT of a `tree_dict` view: boxes for nodes (id, visits N, value V), ellipses
    for action edges (name, N, Q; filled where the prior suggested the action), arrows
    labelled with the observation; `title` (e.g. the rules that fired) labels the graph."""
    lines = ["digraph search_tree {", "  rankdir=TB;",
             '  node [fontname="Helvetica", fontsize=10];',
             '  edge [fontname="Helvetica", fontsize=9];']
    if title:
        lines.append(f"  label={_quote(title)}; labelloc=t;")
    for node in doc["nodes"]:
        hidden = f"\n+{node['hidden_actions']} actions" if node["hidden_actions"] else ""
        label = f"h{node['id']}\nN={node['visits']} V={node['value']:.3g}{hidden}"
        lines.append(f"  h{node['id']} [shape=box, label={_quote(label)}];")
        for edge in node["actions"]:
            name = f"h{node['id']}a{edge['action']}"
            hidden = (f"\n+{edge['hidden_branches']} branches" if edge["hidden_branches"]
                      else "")
            label = f"{edge['name']}\nN={edge['visits']:g} Q={edge['q']:.3g}{hidden}"
            style = ', style=filled, fillcolor="#cde7c8"' if edge["prior"] else ""
            lines.append(f"  {name} [shape=ellipse, label={_quote(label)}{style}];")
            lines.append(f"  h{node['id']} -> {name};")
            for child in edge["children"]:
                label = f"o={child['observation']}"
                lines.append(f"  {name} -> h{child['node']} [label={_quote(label)}];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def _quote(text: str) -> str:
    """`text` as a DOT string literal, its line breaks as DOT's `\\n`."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'
