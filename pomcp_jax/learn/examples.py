"""Learning examples from traces, as in the paper's section 5.2.

For each head predicate h with groundings G(h) (an action atom, or a derived predicate with
a labeller, e.g. target(R)) and each kept step:
* the step executed grounding g of h: a CDPI <<{h(g)}, G(h) \\ {h(g)}>, context>;
* the step did not execute h: a counterexample <<{}, G(h)>, context>;
* for every other grounding g' of an executed h with |G(h)| > 1, an ordering example: the
  first CDPI is preferred to <<{h(g')}, {}>, context> (the paper's eq. 3, one pair per g').
The context of a step is its root features plus the derived labels of the step (so rules for
`east` may use `target(R)`); a task never sees its own head's labels. Identical examples
(same context row, same executed grounding) are merged and their weights summed.

Since exc is always G(h) minus inc, an example is stored as (context row, inc grounding or
-1 for a counterexample, weight).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pomcp_jax.learn.labels import NO_GROUNDING, label
from pomcp_jax.traces import Traces

SELECT = ("above-mean", "below-mean", "all")


@dataclasses.dataclass(frozen=True)
class Task:
    """The merged examples of one head predicate (leading axis E).

    Attributes:
      head: predicate name; entity: the entity domain of its argument (None if 0-ary);
      size: |G(head)| (1 for 0-ary heads).
      context: int32[E] rows of `ExampleSet.contexts`; inc: int32[E] executed grounding,
        -1 for a counterexample; weight: int64[E] (merged multiplicity).
      raw: number of examples before merging.
    """

    head: str
    entity: str | None
    size: int
    context: np.ndarray
    inc: np.ndarray
    weight: np.ndarray
    raw: int

    @property
    def positive(self) -> np.ndarray:
        return self.inc >= 0


@dataclasses.dataclass(frozen=True)
class Orderings:
    """Ordering examples of one head (leading axis P): in context row `context[p]`, the
    answer with `better[p]` is preferred to the one with `worse[p]`; merged weights."""

    head: str
    context: np.ndarray
    better: np.ndarray
    worse: np.ndarray
    weight: np.ndarray
    raw: int


@dataclasses.dataclass(frozen=True)
class ExampleSet:
    """Everything the learner reads.

    Attributes:
      contexts: name -> [U, ...] the distinct contexts (features and derived labels).
      tasks: head -> Task; orderings: head -> Orderings (heads with |G| > 1).
      info: how the examples were chosen (episodes kept, threshold, steps, fraction).
    """

    contexts: dict[str, np.ndarray]
    tasks: dict[str, Task]
    orderings: dict[str, Orderings]
    info: dict

    @property
    def raw_examples(self) -> int:
        return sum(t.raw for t in self.tasks.values())

    @property
    def merged_examples(self) -> int:
        return sum(len(t.weight) for t in self.tasks.values())


def select_episodes(returns: np.ndarray, mode: str = "above-mean",
                    quantile: float | None = None) -> tuple[np.ndarray, float | None]:
    """bool[E] of the episodes to learn from and the return threshold used.

    above-mean (the paper): return >= mean; below-mean: return < mean; all; or, with
    `quantile` q in [0, 1], return >= the q-quantile.
    """
    returns = np.asarray(returns, float)
    if quantile is not None:
        if not 0.0 <= quantile <= 1.0:
            raise ValueError(f"quantile must be in [0, 1], got {quantile}")
        t = float(np.quantile(returns, quantile))
        return returns >= t, t
    if mode == "all":
        return np.ones(returns.shape, bool), None
    t = float(returns.mean())
    if mode == "above-mean":
        return returns >= t, t
    if mode == "below-mean":
        return returns < t, t
    raise ValueError(f"unknown selection {mode!r}; choose from {', '.join(SELECT)}")


@dataclasses.dataclass(frozen=True)
class SelectedSteps:
    """The steps a learner learns from: `chosen` (the selected episodes' traces, renumbered)
    and `steps` (int64[S'] rows of `chosen.steps`), with `info` on how they were chosen."""

    chosen: Traces
    steps: np.ndarray
    info: dict


def selected_steps(traces: Traces, select: str = "above-mean", quantile: float | None = None,
                   fraction: float = 1.0, seed: int = 0) -> SelectedSteps:
    """The steps of the episodes `select_episodes` keeps; `fraction` < 1 keeps that share of
    them (drawn with `seed`), for the paper's robustness study. The rule learner and the
    policy network both learn from exactly these steps."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    keep, threshold = select_episodes(traces.episodes["discounted_return"], select, quantile)
    if not keep.any():
        raise ValueError("no episode passes the selection")
    chosen = traces.select_episodes(keep)
    steps = np.arange(chosen.num_steps)
    if fraction < 1.0:
        rng = np.random.default_rng(seed)
        steps = np.sort(rng.choice(steps, size=max(1, round(fraction * len(steps))),
                                   replace=False))
    info = {"episodes": traces.num_episodes, "episodes_kept": int(keep.sum()),
            "selection": select if quantile is None else f"quantile {quantile}",
            "threshold": threshold, "steps": len(steps), "fraction": fraction,
            "seed": seed}
    return SelectedSteps(chosen, steps, info)


def build_examples(traces: Traces, signature, select: str = "above-mean",
                   quantile: float | None = None, fraction: float = 1.0, seed: int = 0,
                   heads: tuple[str, ...] | None = None) -> ExampleSet:
    """The merged examples of the `selected_steps` of `traces`: each kept step contributes
    its examples to every task."""
    selection = selected_steps(traces, select, quantile, fraction, seed)
    chosen, steps = selection.chosen, selection.steps
    labels = label(chosen, signature)
    columns = {p.name: np.asarray(chosen.features[p.name])[steps] for p in signature.features}
    columns.update({k: v[steps] for k, v in labels.derived.items()})
    rows = np.concatenate([c.reshape(len(steps), -1).astype(np.int64)
                           for c in columns.values()], axis=1)
    _, first, ctx = np.unique(rows, axis=0, return_index=True, return_inverse=True)
    ctx = ctx.reshape(-1).astype(np.int32)
    contexts = {k: v[first] for k, v in columns.items()}
    sizes = dict(signature.entities)
    tasks, orderings = {}, {}
    atoms = {a.name: (a.args[0] if a.args else None) for a in signature.actions}
    for p in signature.derived:
        atoms[p.name] = p.args[0] if p.args else None
    for head, entity in atoms.items():
        if heads is not None and head not in heads:
            continue
        if head in labels.executed:
            inc = labels.executed[head][steps]
        else:
            lab = labels.derived[head][steps]
            inc = np.where(lab.any(1), lab.argmax(1), -1)
        ok = inc != NO_GROUNDING
        inc = np.maximum(inc[ok], -1).astype(np.int32)
        size = sizes[entity] if entity else 1
        tasks[head] = _merge_task(head, entity, size, ctx[ok], inc)
        if size > 1:
            orderings[head] = _orderings(head, size, ctx[ok], inc)
    info = {**selection.info, "contexts": len(first)}
    return ExampleSet(contexts, tasks, orderings, info)


def _merge(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    uniq, counts = np.unique(keys, axis=0, return_counts=True)
    return uniq, counts.astype(np.int64)


def _merge_task(head, entity, size, ctx, inc) -> Task:
    uniq, w = _merge(np.stack([ctx, inc], axis=1)) if len(ctx) else (
        np.zeros((0, 2), np.int32), np.zeros(0, np.int64))
    return Task(head, entity, size, uniq[:, 0].astype(np.int32), uniq[:, 1].astype(np.int32),
                w, len(ctx))


def _orderings(head, size, ctx, inc) -> Orderings:
    pos = inc >= 0
    c, b = np.repeat(ctx[pos], size - 1), np.repeat(inc[pos], size - 1)
    others = np.array([[g for g in range(size) if g != i] for i in range(size)], np.int32)
    worse = others[inc[pos]].reshape(-1) if pos.any() else np.zeros(0, np.int32)
    if not len(c):
        z = np.zeros(0, np.int32)
        return Orderings(head, z, z, z, np.zeros(0, np.int64), 0)
    uniq, w = _merge(np.stack([c, b, worse], axis=1))
    return Orderings(head, uniq[:, 0], uniq[:, 1], uniq[:, 2], w, len(c))


def context_dict(examples: ExampleSet, row: int, exclude: str | None = None) -> dict:
    """The feature/label arrays of one context row (without the head `exclude`)."""
    return {k: v[row] for k, v in examples.contexts.items() if k != exclude}


def _atom(name: str, g: int, entity: str | None) -> str:
    return f"{name}({g})" if entity else name


def to_ilasp(examples: ExampleSet, head: str, signature) -> str:
    """The examples of `head` in ILASP syntax: `#pos(id@penalty, {inc}, {exc}, {ctx}).` and
    `#brave_ordering(id@penalty, e1, e2).` (derived labels of the context become facts)."""
    from pomcp_jax.asp.verify import context_facts

    task = examples.tasks[head]
    label_names = [k for k in examples.contexts if k not in {p.name for p in signature.features}]
    lines, ids = [], {}

    def facts(row):
        one = {k: v[row] for k, v in examples.contexts.items()}
        out = context_facts(one, signature)
        for name in label_names:
            if name == head:
                continue
            for g in np.flatnonzero(np.asarray(one[name]).reshape(-1)):
                out += f" {name}({g})."
        return out

    for e in range(len(task.weight)):
        g = int(task.inc[e])
        inc = [_atom(head, g, task.entity)] if g >= 0 else []
        exc = [_atom(head, x, task.entity) for x in range(task.size) if x != g]
        ids[(int(task.context[e]), g)] = f"{head}_{e}"
        lines.append(f"#pos({head}_{e}@{int(task.weight[e])}, {{{', '.join(inc)}}}, "
                     f"{{{', '.join(exc)}}}, {{{facts(int(task.context[e]))}}}).")
    order = examples.orderings.get(head)
    if order is not None:
        for p in range(len(order.weight)):
            c, b, w = int(order.context[p]), int(order.better[p]), int(order.worse[p])
            alt = f"{head}_alt_{p}"
            lines.append(f"#pos({alt}, {{{_atom(head, w, task.entity)}}}, {{}}, "
                         f"{{{facts(c)}}}).")
            lines.append(f"#brave_ordering({head}_ord_{p}@{int(order.weight[p])}, "
                         f"{ids[(c, b)]}, {alt}).")
    return "\n".join(lines) + "\n"
