"""A choice rule with separable weak constraints -> its brave-optimal atoms, as array code.

The answer sets of `L { candidates } U :- body.` are the subsets S of the available
candidates C with L <= |S| <= U (when the body holds; S = {} when it does not). With separable
weak constraints the cost of S is the sum of per-atom cost vectors, compared
lexicographically from the highest level down -- a total order compatible with addition. So the
best set of each size k takes the k cheapest atoms; the cost of the best size-k set is convex
in k, and the optimal sizes form the interval [#negative, #negative + #zero] clipped to
[L, min(U, |C|)]. Let kmax be the largest optimal size. The union of all optimal sets (the
brave consequences) is then exactly the atoms with fewer than kmax strictly cheaper
available atoms: ties at the threshold are all included, zero-cost atoms are included when
the bounds allow, and nothing is chosen when kmax = 0. `L > min(U, |C|)` with a true body has
no answer set (the whole program is unsatisfiable).

Candidates are flattened over the chosen predicates' tables: K = sum of their sizes, a few
tens at most, so the pairwise `[B, K, K]` comparison is cheap and needs no sort.
"""

from __future__ import annotations

import math

from pomcp_jax.asp import expr as E


def run_choice(env: E.Env, step, sizes):
    """`({key: bool[B, dims]}, infeasible bool[B])` for one `ChoiceStep`."""
    xp = env.xp
    batch = env.batch

    def table(parts, key, kind):
        shape = (batch,) + sizes[key]
        dtype = bool if kind == "any" else xp.int32
        out = xp.zeros(shape, dtype=dtype)
        for part in parts:
            if part.key == key:
                val = E.place(env, part.frame, part.body.eval(env, part.frame), part.head,
                              sizes[key], kind)
                out = xp.logical_or(out, val) if kind == "any" else xp.add(out, val)
        return xp.reshape(out, (batch, -1))

    avail = xp.concatenate([table(step.candidates, k, "any") for k in step.keys], axis=1)
    if step.forbidden:
        banned = xp.concatenate([table(step.forbidden, k, "any") for k in step.keys], axis=1)
        avail = xp.logical_and(avail, xp.logical_not(banned))
    if step.body is not None:
        frame, body = step.body
        fires = E.place(env, frame, body.eval(env, frame), (), (), "any")
    else:
        fires = xp.ones((batch,), dtype=bool)
    avail = xp.logical_and(avail, fires[:, None])
    costs = []  # highest level first, each int32[B, K]
    for level in step.levels:
        parts = [c for c in step.costs if c.level == level]
        costs.append(xp.concatenate([table(parts, k, "sum") for k in step.keys], axis=1))
    n = xp.sum(avail, axis=1, dtype=xp.int32)
    if costs:
        sign = xp.zeros_like(costs[0])
        for c in reversed(costs):  # the highest level decides last, so it wins
            sign = xp.where(xp.not_equal(c, 0), xp.sign(c), sign)
        negative = xp.sum(xp.logical_and(avail, xp.less(sign, 0)), axis=1, dtype=xp.int32)
        zero = xp.sum(xp.logical_and(avail, xp.equal(sign, 0)), axis=1, dtype=xp.int32)
        less = xp.zeros(avail.shape + avail.shape[1:], dtype=bool)  # less[b, i, j]: i < j
        equal = xp.ones(avail.shape + avail.shape[1:], dtype=bool)
        for c in costs:
            ci, cj = c[:, :, None], c[:, None, :]
            less = xp.logical_or(less, xp.logical_and(equal, xp.less(ci, cj)))
            equal = xp.logical_and(equal, xp.equal(ci, cj))
        cheaper = xp.sum(xp.logical_and(avail[:, :, None], less), axis=1, dtype=xp.int32)
    else:
        negative = xp.zeros_like(n)
        zero = n
        cheaper = xp.zeros(avail.shape, dtype=xp.int32)
    lower = step.lower
    top = n if step.upper is None else xp.minimum(n, step.upper)
    infeasible = xp.logical_and(fires, xp.less(top, lower))
    kmax = xp.clip(xp.add(negative, zero), lower, xp.maximum(top, lower))
    brave = xp.logical_and(avail, xp.less(cheaper, kmax[:, None]))
    out, start = {}, 0
    for key, shape in zip(step.keys, step.sizes):
        width = math.prod(shape)
        out[key] = xp.reshape(brave[:, start:start + width], (batch,) + shape)
        start += width
    return out, infeasible


def describe_choice(step, head_text, reduce_text) -> list[str]:
    """Text lines for `CompiledRules.describe()`."""
    bounds = f"{step.lower} <= |S| <= {'inf' if step.upper is None else step.upper}"
    names = ", ".join(f"{k[0]}/{k[1]}" for k in step.keys)
    lines = [f"{step.loc}: choice over {names}: S subset of candidates, {bounds}"
             + ("" if step.body is None else
                f", when {reduce_text(step.body[0], (), step.body[1])}")]
    for part in step.candidates:
        lines.append(f"    candidate {head_text(part.key, part.head, part.frame)} |= "
                     f"{reduce_text(part.frame, part.head, part.body)}")
    for part in step.forbidden:
        lines.append(f"    {part.loc}: forbidden {head_text(part.key, part.head, part.frame)}"
                     f" |= {reduce_text(part.frame, part.head, part.body)}")
    for part in step.costs:
        lines.append(f"    {part.loc}: cost@{part.level} "
                     f"{head_text(part.key, part.head, part.frame)} += "
                     f"{reduce_text(part.frame, part.head, part.body, 'sum')}")
    order = " > ".join(f"@{lvl}" for lvl in step.levels) or "none"
    lines.append(f"    brave = available & (#strictly cheaper available < kmax), costs compared "
                 f"lexicographically ({order}), kmax = clip(#negative + #zero, {step.lower}, "
                 f"min({'inf' if step.upper is None else step.upper}, #available))")
    return lines
