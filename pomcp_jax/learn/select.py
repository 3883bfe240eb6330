"""Choosing the hypothesis: exact optimisation with clingo, a greedy start, weak constraints.

Objective: by default ILASP's, one sum `penalty * (weight of uncovered examples) + length`
(penalty 1: a rule must pay for its length in examples, so noise does not buy rules);
with `penalty=None`, lexicographic: first the uncovered weight, then the length. Before
clingo sees the task, examples with identical coverage over the candidates are merged, and
examples no candidate can change (a positive example no candidate derives, a counterexample
no candidate violates) are left out as constants. The encoding (written ground into clingo's
backend, see `_ground`):

    { in(R) : cand(R) }.
    viol(E) :- in(R), bad(R,E).
    cov(E)  :- in(R), pos(R,E), not viol(E).
    :~ pex(E,W), not cov(E). [W@2,E]      :~ cex(E,W), viol(E). [W@2,E]
    :~ in(R), len(R,L). [L@1,rule,R]
    two(E) :- pex(E,_), #count{R : in(R), pos(R,E)} >= 2.
    :- in(R), need(R,N), #sum{W,E : pos(R,E), pex(E,W), not viol(E), not two(E)} < N.

(lexicographic: levels 2 and 1; ILASP's sum: both at level 1, example weights times P).

Exact reductions before clingo (none changes the optimum): a candidate *dominated* by
another (derives a superset of its inc atoms, violates a subset, is no longer) is dropped; so
is a candidate that, under the sum objective, cannot pay for its own length even if it were
the only rule deriving its examples. In the encoding, the same argument is a cut that prunes
non-minimal hypotheses: a chosen rule must be the only chosen rule deriving positive examples
worth at least its length (else dropping it is no worse), which is what lets clingo prove
optimality in a fraction of a second where plain branch-and-bound times out.

A greedy hypothesis improved by local search (add / drop / swap one rule) seeds clingo's
domain heuristic and bounds its first model (`--opt-mode=opt,BOUND`); if the time limit
stops the search, the best hypothesis found is returned with `optimal=False`.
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
    length; optimal: clingo proved the optimum (over the candidates it was given);
    lower: a proven lower bound on the optimum over those candidates, in the objective's
    units (penalty * uncovered + length; lexicographic: the uncovered weight), or None
    when the strategy gives none (bb proves no bound before it finishes)."""

    chosen: tuple[int, ...]
    penalty: int
    length: int
    optimal: bool
    seconds: float
    greedy_penalty: int
    lower: int | None = None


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


def _costs(derived, viol, pos, bad, positive, weight, length, base_len, penalty):
    """The objective of H + r for every candidate r at once (H given by its derived/viol
    rows bool[E] and its length): int64[R, 2] rows (primary, secondary)."""
    d = derived[None, :] | pos
    v = viol[None, :] | bad
    covered = np.where(positive[None, :], d, True) & ~v
    pen = (~covered * weight[None, :]).sum(1)
    ln = base_len + length
    if penalty is None:
        return np.stack([pen, ln], 1)
    return np.stack([penalty * pen + ln, np.zeros_like(pen)], 1)


def _rows(chosen, pos, bad):
    if not chosen:
        z = np.zeros(pos.shape[1], bool)
        return z, z
    return pos[list(chosen)].any(0), bad[list(chosen)].any(0)


def greedy(pos, bad, positive, weight, length, max_rules: int | None = None,
           penalty: int | None = None) -> list[int]:
    """A good hypothesis fast: add the rule that lowers the objective most while one does,
    then local search (drop one rule, or swap one for another) until no move helps.
    Vectorized over candidates: each move scans all of them in one [R, E] operation."""
    weight = np.asarray(weight, np.int64)
    length = np.asarray(length, np.int64)
    chosen: list[int] = []
    best = objective(chosen, pos, bad, positive, weight, length, penalty)
    while pos.shape[0]:
        moves = []  # (cost, new hypothesis)
        room = max_rules is None or len(chosen) < max_rules
        bases = [(chosen, room)] + [([c for c in chosen if c != h], True) for h in chosen]
        for i, (base, can_add) in enumerate(bases):
            if i:  # drop one rule
                moves.append((objective(base, pos, bad, positive, weight, length, penalty),
                              base))
            if can_add:
                d, v = _rows(base, pos, bad)
                c = _costs(d, v, pos, bad, positive, weight, length,
                           int(length[base].sum()) if base else 0, penalty)
                c[base + chosen] = np.iinfo(np.int64).max  # no duplicates, no no-op swap
                r = int(np.lexsort((c[:, 1], c[:, 0]))[0])
                moves.append(((int(c[r, 0]), int(c[r, 1])), sorted(base + [r])))
        cost, hyp = min(moves, key=lambda m: m[0])
        if cost >= best:
            break
        best, chosen = cost, hyp
    return chosen


def merge_examples(pos, bad, positive, weight):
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


def useful(pos, bad, positive, weight, length, penalty: int | None = None,
           max_dominance: int = 2000) -> np.ndarray:
    """bool[R]: candidates that may be in an optimal hypothesis (exact reductions).

    Dropped: (1) a candidate whose undisputed gain -- the weight of positive examples it
    derives without violating -- cannot pay for its length (sum objective: penalty * gain <
    length; lexicographic: gain 0): removing it from any hypothesis is no worse; (2) a
    candidate dominated by another (pos superset, bad subset, length <=; ties broken by
    index): swapping it for its dominator is no worse. Dominance is O(R^2 E) in bool
    matrix products, fine for the few hundred candidates clingo is given (skipped above
    `max_dominance` candidates)."""
    weight = np.asarray(weight, np.int64)
    gain = ((pos & ~bad & positive[None, :]) * weight[None, :]).sum(1)
    ok = gain * penalty >= length if penalty is not None else gain > 0
    idx = np.flatnonzero(ok)
    if not 2 <= len(idx) <= max_dominance:
        return ok
    p = pos[idx].astype(np.float32)
    b = bad[idx].astype(np.float32)
    # sup[i, j]: candidate j derives every inc atom i does and violates nothing i does not
    sup = ((p @ (1 - p).T) == 0).T & ((b @ (1 - b).T) == 0)
    sup = sup.T  # sup[i, j]: j dominates-or-equals i in coverage
    ln = np.asarray(length)[idx]
    no_longer = ln[None, :] <= ln[:, None]
    same = sup & sup.T & (ln[None, :] == ln[:, None])
    order = np.arange(len(idx))
    strict = sup & no_longer & (~same | (order[None, :] < order[:, None]))
    np.fill_diagonal(strict, False)
    out = np.zeros(len(pos), bool)
    out[idx[~strict.any(1)]] = True
    return out


def _ground(ctl: clingo.Control, p, b, kind, w, length, need, start, penalty, max_rules
            ) -> list[int]:
    """Writes the ground encoding (module docstring) straight into clingo's backend: one
    weight rule per example instead of one fact per (rule, example) pair, which saves the
    parsing and grounding of ~10^5 facts (about a second per head). Returns the literal of
    `in(r)` per candidate."""
    r_count, _ = p.shape
    hi, scale = (2, 1) if penalty is None else (1, penalty)
    with ctl.backend() as bk:
        ins = [bk.add_atom(clingo.Function("in", [clingo.Number(r)])) for r in range(r_count)]
        bk.add_rule(ins, [], choice=True)
        ok_lit: dict[int, int] = {}
        minimize = []
        for e in range(p.shape[1]):
            rb = np.flatnonzero(b[:, e])
            viol = None
            if len(rb):
                viol = bk.add_atom()
                bk.add_weight_rule([viol], 1, [(ins[r], 1) for r in rb])
            if kind[e]:
                body = [(ins[r], 1) for r in np.flatnonzero(p[:, e])]
                derived, two, cov, ok = bk.add_atom(), bk.add_atom(), bk.add_atom(), bk.add_atom()
                bk.add_weight_rule([derived], 1, body)
                bk.add_weight_rule([two], 2, body)
                bk.add_rule([cov], [derived] + ([-viol] if viol else []))
                bk.add_rule([ok], [-two] + ([-viol] if viol else []))
                ok_lit[e] = ok
                minimize.append((-cov, int(w[e]) * scale))
            elif viol is not None:
                minimize.append((viol, int(w[e]) * scale))
        bk.add_minimize(hi, minimize)
        bk.add_minimize(1, [(ins[r], int(length[r])) for r in range(r_count)])
        for r in range(r_count):  # the minimality cut
            alone = [(ok_lit[e], int(w[e])) for e in np.flatnonzero(p[r] & kind)]
            pays = bk.add_atom()
            bk.add_weight_rule([pays], int(need[r]), alone)
            bk.add_rule([], [ins[r], -pays])
        if max_rules is not None:
            over = bk.add_atom()
            bk.add_weight_rule([over], max_rules + 1, [(lit, 1) for lit in ins])
            bk.add_rule([], [over])
        for r in start:
            bk.add_heuristic(ins[r], clingo.backend.HeuristicType.True_, 1, 0, [])
    return ins


def select(pos: np.ndarray, bad: np.ndarray, positive: np.ndarray, weight: np.ndarray,
           length: np.ndarray, time_limit: float | None = 10.0, max_rules: int | None = None,
           strategy: str = "bb", penalty: int | None = None, threads: int = 1,
           clingo_args: tuple[str, ...] = (), start: tuple[int, ...] = ()) -> Selection:
    """The optimal hypothesis over candidates (pos/bad bool[R, E], length int[R]) by clingo;
    `chosen` indexes the given candidates. `optimal` is True only when clingo exhausted the
    search (the optimum is proven); otherwise the best hypothesis found is returned.
    `start` (indices of the given candidates) is a known hypothesis: clingo starts from the
    better of it and the greedy one. `time_limit` None: no clock (a `--solve-limit` in
    `clingo_args` then bounds the search)."""
    t0 = time.perf_counter()
    weight = np.asarray(weight, np.int64)
    length = np.asarray(length, np.int64)
    # everything below works on merged examples: the same objective up to a constant
    p, b, kind, w, constant = merge_examples(pos, bad, positive, weight)
    keep = np.flatnonzero(useful(p, b, kind, w, length, penalty))
    p, b, kind, w, more = merge_examples(p[keep], b[keep], kind, w)
    constant += more
    sub_len = length[keep]
    if not len(keep):  # no rule can help: the empty hypothesis is optimal
        return Selection((), constant, 0, True, time.perf_counter() - t0, constant,
                         constant * (penalty or 1))
    given = [int(i) for i in np.flatnonzero(np.isin(keep, start))]
    start = greedy(p, b, kind, w, sub_len, max_rules, penalty)
    if (given and (max_rules is None or len(given) <= max_rules)
          and objective(given, p, b, kind, w, sub_len, penalty)
          < objective(start, p, b, kind, w, sub_len, penalty)):
        start = given
    g_pen = objective(start, p, b, kind, w, sub_len)[0] + constant
    need = [1 if penalty is None else -(-int(n) // penalty) for n in sub_len]
    # the start's cost as clingo counts it (constants left out): its first model is no worse
    pen, ln = objective(start, p, b, kind, w, sub_len)
    bound = f"{penalty * pen + ln}" if penalty is not None else f"{pen},{ln}"
    args = [f"--opt-mode=opt,{bound}", f"--opt-strategy={strategy}", "--heuristic=Domain",
            "--warn=none"]
    if threads > 1:
        args.append(f"--parallel-mode={threads},compete")
    args += list(clingo_args)
    ctl = clingo.Control(args)
    in_lits = _ground(ctl, p, b, kind, w, sub_len, need, start, penalty, max_rules)
    best: list = []

    def on_model(model: clingo.Model) -> None:
        best[:] = [[r for r, lit in enumerate(in_lits) if model.is_true(lit)],
                   list(model.cost)]

    with ctl.solve(on_model=on_model, async_=True) as handle:
        # the limit covers the whole call: merging, greedy and grounding count against it
        finished = handle.wait(None if time_limit is None
                               else max(time_limit - (time.perf_counter() - t0), 0.01))
        if not finished:
            handle.cancel()
        result = handle.get()
    # exhausted with no model under the bound: nothing beats the start, which is optimal
    optimal = bool(finished and result.exhausted)
    chosen = sorted(best[0]) if best else start
    if (objective(start, p, b, kind, w, sub_len, penalty)
            < objective(chosen, p, b, kind, w, sub_len, penalty)):
        chosen = start
    pen, ln = objective(chosen, p, b, kind, w, sub_len)
    pen += constant
    scale = penalty or 1
    if optimal:
        lower = scale * pen + (ln if penalty is not None else 0)
    elif strategy.startswith("usc") and penalty is not None:
        # core-guided search raises a lower bound as it goes (clasp's summary.lower)
        lower = scale * constant + int(sum(ctl.statistics["summary"]["lower"]))
    else:
        lower = None
    return Selection(tuple(int(keep[c]) for c in chosen), pen, ln, optimal,
                     time.perf_counter() - t0, g_pen, lower)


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
