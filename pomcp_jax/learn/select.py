"""Choosing the hypothesis: exact optimisation with clingo, a greedy start, weak constraints.

Objective: by default ILASP's, one sum `penalty * (weight of uncovered examples) + length`
(penalty 1: a rule must pay for its length in examples, so noise does not buy rules);
with `penalty=None`, lexicographic: first the uncovered weight, then the length. Before clingo sees the task, examples
with identical coverage over the candidates are merged, and examples no candidate can change
(a positive example no candidate derives, a counterexample no candidate violates) are left
out as constants. The encoding:

    { in(R) : cand(R) }.
    viol(E) :- in(R), bad(R,E).
    cov(E)  :- in(R), pos(R,E), not viol(E).
    :~ pex(E,W), not cov(E). [W@2,E]      :~ cex(E,W), viol(E). [W@2,E]
    :~ in(R), len(R,L). [L@1,rule,R]

The greedy hypothesis seeds clingo's domain heuristic; if the time limit stops the search
the best model found is returned with `optimal=False`.
"""

from __future__ import annotations

import dataclasses
import itertools
import time

import clingo
import numpy as np

from pomcp_jax.learn.coverage import pack


@dataclasses.dataclass(frozen=True)
class Selection:
    """chosen: indices into the candidates; penalty: uncovered weight; length: summed
    length; optimal: clingo proved the optimum (over the candidates it was given)."""

    chosen: tuple[int, ...]
    penalty: int
    length: int
    optimal: bool
    seconds: float
    greedy_penalty: int


def objective(chosen, pos: np.ndarray, bad: np.ndarray, positive: np.ndarray,
              weight: np.ndarray, length: np.ndarray, penalty: int | None = None
              ) -> tuple[int, int]:
    """The cost of a hypothesis; pos/bad bool[R, E], positive bool[E].

    penalty None: (uncovered weight, length), lexicographic; an integer P: ILASP's single
    sum (P * uncovered weight + length, 0)."""
    chosen = list(chosen)
    if chosen:
        derived = pos[chosen].any(0)
        viol = bad[chosen].any(0)
    else:
        derived = np.zeros(pos.shape[1], bool)
        viol = derived
    covered = np.where(positive, derived, True) & ~viol
    pen, ln = int(weight[~covered].sum()), int(length[chosen].sum())
    return (pen, ln) if penalty is None else (penalty * pen + ln, 0)


def greedy(pos, bad, positive, weight, length, max_rules: int | None = None,
           penalty: int | None = None) -> list[int]:
    """Add the rule that lowers the objective most, while one does."""
    chosen: list[int] = []
    best = objective(chosen, pos, bad, positive, weight, length, penalty)
    while max_rules is None or len(chosen) < max_rules:
        trial = None
        for r in range(pos.shape[0]):
            if r in chosen:
                continue
            cost = objective(chosen + [r], pos, bad, positive, weight, length, penalty)
            if cost < best and (trial is None or cost < trial[0]):
                trial = (cost, r)
        if trial is None:
            break
        best = trial[0]
        chosen.append(trial[1])
    return chosen


def _merge_examples(pos, bad, positive, weight):
    """Examples with identical (kind, pos column, bad column) merged; constants dropped.

    Returns (pos, bad, positive, weight, constant_penalty)."""
    cols = np.concatenate([positive[None, :], pos, bad], axis=0).T  # [E, 1 + 2R]
    keys, inverse = np.unique(pack(cols), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    w = np.bincount(inverse, weights=weight, minlength=len(keys)).astype(np.int64)
    first = np.zeros(len(keys), np.int64)
    first[inverse[::-1]] = np.arange(len(inverse))[::-1]
    p, b, kind = pos[:, first], bad[:, first], positive[first]
    never_derived = kind & ~(p & ~b).any(0)
    never_violated = ~kind & ~b.any(0)
    constant = int(w[never_derived].sum())
    keep = ~never_derived & ~never_violated
    return p[:, keep], b[:, keep], kind[keep], w[keep], constant


def select(pos: np.ndarray, bad: np.ndarray, positive: np.ndarray, weight: np.ndarray,
           length: np.ndarray, time_limit: float = 10.0, max_rules: int | None = None,
           strategy: str = "bb", penalty: int | None = None) -> Selection:
    """The optimal hypothesis over candidates (pos/bad bool[R, E]) by clingo."""
    t0 = time.perf_counter()
    weight = np.asarray(weight, np.int64)
    start = greedy(pos, bad, positive, weight, length, max_rules, penalty)
    g_pen = objective(start, pos, bad, positive, weight, length)[0]
    hi, wp = ("2", "W") if penalty is None else ("1", f"W*{penalty}")
    p, b, kind, w, constant = _merge_examples(pos, bad, positive, weight)
    facts = [f"cand({r}). len({r},{int(length[r])})." for r in range(pos.shape[0])]
    for r, e in zip(*np.nonzero(p)):
        facts.append(f"pos({r},{e}).")
    for r, e in zip(*np.nonzero(b)):
        facts.append(f"bad({r},{e}).")
    for e in range(len(w)):
        facts.append(f"{'pex' if kind[e] else 'cex'}({e},{int(w[e])}).")
    facts += [f"#heuristic in({r}). [1,true]" for r in start]
    program = """
    { in(R) : cand(R) }.
    viol(E) :- in(R), bad(R,E).
    cov(E) :- in(R), pos(R,E), not viol(E).
    :~ pex(E,W), not cov(E). [WP@HI,ex,E]
    :~ cex(E,W), viol(E). [WP@HI,ex,E]
    :~ in(R), len(R,L). [L@1,rule,R]
    #show in/1.
    """.replace("WP", wp).replace("HI", hi)
    if max_rules is not None:
        program += f":- #count{{R : in(R)}} > {max_rules}.\n"
    ctl = clingo.Control(["--opt-mode=opt", f"--opt-strategy={strategy}", "--heuristic=Domain",
                          "--warn=none"])
    ctl.add("base", [], program + "\n".join(facts))
    ctl.ground([("base", [])])
    best: list = []

    def on_model(model: clingo.Model) -> None:
        best[:] = [[s.arguments[0].number for s in model.symbols(shown=True)],
                   list(model.cost)]

    with ctl.solve(on_model=on_model, async_=True) as handle:
        finished = handle.wait(time_limit)
        if not finished:
            handle.cancel()
        result = handle.get()
    optimal = bool(finished and result.exhausted)
    chosen = sorted(best[0]) if best else start
    if (objective(start, pos, bad, positive, weight, length, penalty)
            < objective(chosen, pos, bad, positive, weight, length, penalty)):
        chosen, optimal = start, False
    pen, ln = objective(chosen, pos, bad, positive, weight, length)
    del constant
    return Selection(tuple(int(c) for c in chosen), pen, ln, optimal,
                     time.perf_counter() - t0, g_pen)


def brute_force(pos, bad, positive, weight, length, max_rules: int = 2,
                penalty: int | None = None) -> tuple[int, int]:
    """The optimum over all hypotheses of at most `max_rules` rules (for tests)."""
    best = objective([], pos, bad, positive, weight, length, penalty)
    for k in range(1, max_rules + 1):
        for combo in itertools.combinations(range(pos.shape[0]), k):
            best = min(best, objective(combo, pos, bad, positive, weight, length, penalty))
    return best


# ---- weak constraints --------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class WeakConstraint:
    """`:~ head(R), [cond(R),] feature(R,X). [sign*X@level, R, X]`."""

    feature: str
    sign: int
    level: int
    cond: str | None = None

    def text(self, head: str, var: str = "R") -> str:
        body = [f"{head}({var})"] + ([f"{self.cond}({var})"] if self.cond else [])
        body.append(f"{self.feature}({var},X)")
        w = "X" if self.sign > 0 else "-X"
        return f":~ {', '.join(body)}. [{w}@{self.level}, {var}, X]"


def weak_costs(constraints, contexts: dict[str, np.ndarray], rows: np.ndarray,
               atoms: np.ndarray) -> np.ndarray:
    """int64[P, levels]: the cost vector of choosing `atoms[p]` in context `rows[p]`,
    levels ordered highest first (as clingo's Model.cost)."""
    levels = sorted({c.level for c in constraints}, reverse=True)
    out = np.zeros((len(rows), len(levels)), np.int64)
    for c in constraints:
        x = np.asarray(contexts[c.feature])[rows, atoms].astype(np.int64) * c.sign
        if c.cond:
            x = np.where(np.asarray(contexts[c.cond])[rows, atoms].astype(bool), x, 0)
        out[:, levels.index(c.level)] += x
    return out


def respected(constraints, orderings, contexts, candidate) -> np.ndarray:
    """bool[P]: the better answer is strictly cheaper than the worse (lexicographically).

    `candidate` bool[U, n] says which groundings are candidates; pairs whose worse atom is
    no candidate are respected whatever the constraints (no such answer set)."""
    if not constraints:
        return np.zeros(len(orderings.weight), bool)
    cb = weak_costs(constraints, contexts, orderings.context, orderings.better)
    cw = weak_costs(constraints, contexts, orderings.context, orderings.worse)
    diff = cw - cb  # > 0 at the first differing level: better is cheaper
    nz = diff != 0
    first = np.where(nz.any(1), nz.argmax(1), 0)
    lex = nz.any(1) & (diff[np.arange(len(diff)), first] > 0)
    return lex


def select_weak(features: tuple[str, ...], conds: tuple[str, ...], orderings, contexts,
                candidate: np.ndarray, max_constraints: int = 2):
    """The best set of at most two weak constraints (exhaustive: exact) on the ordering
    examples whose two atoms are both candidates. Returns (constraints, respected weight,
    total weight)."""
    both = (candidate[orderings.context, orderings.better]
            & candidate[orderings.context, orderings.worse])
    sub = dataclasses.replace(orderings, context=orderings.context[both],
                              better=orderings.better[both], worse=orderings.worse[both],
                              weight=orderings.weight[both])
    total = int(sub.weight.sum())
    pool = [WeakConstraint(f, s, 1, c) for f in features for s in (1, -1)
            for c in (None,) + conds]
    best = ((), 0, 0)
    for k in range(1, max_constraints + 1):
        for combo in itertools.permutations(pool, k):
            cs = tuple(dataclasses.replace(c, level=k - i) for i, c in enumerate(combo))
            score = int(sub.weight[respected(cs, sub, contexts, candidate)].sum())
            size = sum(2 + (c.cond is not None) for c in cs)
            if (score, -size) > (best[1], -best[2]):
                best = (cs, score, size)
    return best[0], best[1], total
