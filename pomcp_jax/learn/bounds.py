"""Lower bounds on the selection objective (`reduce.Problem`), for the bound rule and gaps.

All bounds hold for the hypotheses made of the problem's candidates, so they hold for every
hypothesis that could beat a known one once the exact reductions have run (any such H turns
into one of the candidates left, at no higher cost). With g(r) = the counterexample weight
r violates and U(γ) = the union of good[t] over the candidates with g(t) <= γ:

* every H containing r pays len(r) + P * w(bad[r] + the positives no candidate covers);
* a non-empty H whose largest g is γ pays P * γ for counterexamples and covers only
  positives in U(γ): f(H) >= min len + P * T(γ), T(γ) = γ + w(Pos - U(γ)) (the threshold
  bound is the minimum over γ);
* an H containing r either has no rule with g above g(r): it pays P * g(r), loses the
  positives r violates and every positive outside U(g(r)); or it has one: then it pays
  P * T(γ) for some γ > g(r) and another rule's length;
* relative to r (`relative_bounds`): the cheapest H containing r, H_r, either is {r} or
  holds other rules, and each of those, t, pays for itself (dropping t from H_r costs no
  less): P * w(fresh_r(t)) >= len(t), fresh_r(t) = the positives t derives that r neither
  derives nor violates. With g_r(t) = the counterexample weight t violates and r does not
  and U_r(γ) = the union of good[t] over the candidates that pay beside r with
  g_r(t) <= γ, such an H_r whose largest g_r is γ pays len(r) + another rule's length +
  P * (w(bad[r]) + γ + w(the positives r neither derives nor violates, outside U_r(γ))).
  Rules that specialise r add no counterexample to it (g_r = 0) and few fresh positives,
  so U_r(γ) is far smaller than U(γ) and the bound far larger; it costs R^2 E (matrix
  products) where the others cost R E;
* covering (`cover_bounds`): an H whose largest g lies in (γ', γ] holds only rules with
  g <= γ and pays P * (γ' + 1) for counterexamples; what it pays besides, len(H) + P * w(the
  positives it does not derive), is at least sum y for any prices y on the positives with
  0 <= y(e) <= P * w(e) that charge no rule t with g(t) <= γ more than its length
  (sum of y over good[t] <= len(t): LP duality for covering the positives with rules that
  cost their length, each positive left out at P * w(e)). For an H that holds r, the
  positives r derives are paid for by r: sum y over the others. This is the bound that
  counts the rules an H needs: the others allow one rule's length however many it takes to
  cover the positives they count as covered. The prices come from dual ascent (each
  positive in turn at the smallest slack of the rules that derive it), in integers; γ runs
  over quantiles of g. It costs R Q per level (Q positives).

`tests/test_learn_reduce.py` checks each against brute force.
"""

from __future__ import annotations

import numpy as np

from pomcp_jax.learn.coverage import pack
from pomcp_jax.learn.reduce import Problem, unpack

INF = np.iinfo(np.int64).max // 4


def simple_bounds(p: Problem) -> np.ndarray:
    """int64[R]: len(r) + P * w(bad[r] + the positives no candidate covers) (+ constant)."""
    never = pack(p.positive) & ~np.bitwise_or.reduce(p.good, axis=0)
    return p.constant + p.length + p.penalty * p.weighted(p.bad | never[None, :])


def _counterexample_weight(p: Problem) -> np.ndarray:
    """int64[R]: g, the counterexample weight each candidate violates."""
    return p.weighted(p.bad & pack(~p.positive)[None, :])


def _levels(p: Problem):
    """(g, order, end, union, T): g int64[R]; order: candidates by g; end[r]: the last
    position of r's level in order; union uint64[R, W]: U at each position; T int64[R]:
    T(γ) at each position (exact at the end of a level, larger before it)."""
    g = _counterexample_weight(p)
    order = np.argsort(g, kind="stable")
    union = np.bitwise_or.accumulate(p.good[order], axis=0)
    end = np.searchsorted(g[order], g, side="right") - 1
    wpos = int(p.weight[p.positive].sum())
    return g, order, end, union, g[order] + wpos - p.weighted(union)


def threshold_bound(p: Problem) -> int:
    """A lower bound on f(H) over every non-empty H of p's candidates (module docstring)."""
    if not p.size:
        return INF
    _, order, _, _, t = _levels(p)
    shortest = np.minimum.accumulate(p.length[order])
    return int((p.constant + shortest + p.penalty * t).min())


def member_bounds(p: Problem, incumbent: int | None = None) -> np.ndarray:
    """int64[R]: for each candidate r, a lower bound on f(H) over every H of p's candidates
    that contains r (the larger of the first and the third bound of the module docstring;
    `incumbent` is not needed: it is there for `eliminate`)."""
    if not p.size:
        return np.zeros(0, np.int64)
    g, _, end, union, t = _levels(p)
    positive = pack(p.positive)[None, :]
    lost = (p.bad & positive) | (positive & ~union[end])  # union[end] holds good[r]
    no_higher = p.penalty * (g + p.weighted(lost))
    suffix = np.minimum.accumulate(t[::-1])[::-1]  # min of T over positions >= k
    higher = np.where(end + 1 < p.size, suffix[np.minimum(end + 1, p.size - 1)], INF)
    some_higher = p.penalty * higher + int(p.length.min())
    split = p.constant + p.length + np.minimum(no_higher, some_higher)
    return np.maximum(simple_bounds(p), split)


def single_costs(p: Problem) -> np.ndarray:
    """int64[R]: f({r}) for every candidate (one rule alone)."""
    wpos = int(p.weight[p.positive].sum())
    return (p.constant + p.length
            + p.penalty * (wpos - p.weighted(p.good) + _counterexample_weight(p)))


def _prices(rule_of: np.ndarray, starts: np.ndarray, stops: np.ndarray, order: np.ndarray,
            length: np.ndarray, cap: np.ndarray) -> np.ndarray:
    """int64[Q]: prices y on the positives, 0 <= y <= cap, that charge no rule more than its
    `length` int64[R], by dual ascent: each positive in `order` priced at the smallest slack
    left of the rules deriving it, rule_of[starts[e]:stops[e]]."""
    y = cap.astype(np.int64).copy()  # a positive no rule derives costs its cap
    slack = length.astype(np.int64).copy()
    for e in order:
        if stops[e] > starts[e]:
            rules = rule_of[starts[e]:stops[e]]
            price = min(int(y[e]), int(slack[rules].min()))
            y[e] = price
            slack[rules] -= price
    return y


def cover_bounds(p: Problem, incumbent: int | None = None, levels: int = 24
                 ) -> np.ndarray:
    """int64[R]: for each candidate r, a lower bound on f(H) over every H of p's candidates
    that contains r: the larger of `member_bounds` and the covering bound (module
    docstring) over `levels` intervals of the largest counterexample weight g
    (`incumbent` is not needed: it is there for `eliminate`)."""
    if not p.size:
        return np.zeros(0, np.int64)
    positive = p.positive
    g = _counterexample_weight(p)
    derives = unpack(p.good, len(p.weight))[:, positive]  # [R, Q]
    q = derives.shape[1]
    cap = p.penalty * p.weight[positive]
    values = np.unique(g)
    ends = values[np.unique(np.linspace(0, len(values) - 1, min(levels, len(values)))
                            .round().astype(np.int64))]
    # (positive, rule) pairs grouped by positive, each group's rules by g: the rules an H
    # of level j can hold are a prefix of every group
    by_g = np.argsort(g, kind="stable")
    positive_of, rank = np.nonzero(np.ascontiguousarray(derives[by_g].T))
    rule_of = by_g[rank]
    level_of = np.searchsorted(ends, g)[rule_of]
    starts = np.searchsorted(positive_of, np.arange(q))
    usable = np.bincount(positive_of * len(ends) + level_of, minlength=q * len(ends))
    stops = starts[:, None] + usable.reshape(q, len(ends)).cumsum(1)  # [Q, levels]
    # the positives whose cheapest rule (the fewest length units per positive it derives)
    # is dearest go first: rules that cover much for their length would otherwise be
    # charged to the limit by the first positives
    per_positive = p.length / np.maximum(derives.sum(1), 1)
    # each group's running minimum: an offset that falls from group to group makes one
    # accumulate over all pairs restart at every group
    offset = (float(per_positive.max(initial=0.0)) + 1.0) * positive_of
    running = np.minimum.accumulate(per_positive[rule_of] - offset) + offset
    prices = np.zeros((q, len(ends)))  # float64: exact for these integers
    for j in range(len(ends)):
        cheapest = np.full(q, np.inf)
        some = stops[:, j] > starts
        cheapest[some] = running[stops[some, j] - 1]
        order = np.argsort(-cheapest, kind="stable")
        prices[:, j] = _prices(rule_of, starts, stops[:, j], order, p.length, cap)
    paid = np.concatenate([  # [R, levels], in row blocks of bounded memory
        np.rint(derives[i:i + 4096].astype(np.float64) @ prices).astype(np.int64)
        for i in range(0, p.size, 4096)])
    lows = np.concatenate([values[:1], ends[:-1] + 1])
    at = (p.constant + p.length[:, None] + p.penalty * np.maximum(lows[None, :], g[:, None])
          + prices.sum(0).astype(np.int64)[None, :] - paid)
    at[g[:, None] > ends[None, :]] = INF  # r cannot be in an H whose largest g is below g(r)
    return np.maximum(member_bounds(p), at.min(1))


def relative_bounds(p: Problem, incumbent: int | None = None, block: int = 512
                    ) -> np.ndarray:
    """int64[R]: for each candidate r, a lower bound on f(H) over every H of p's candidates
    that contains r: the larger of `cover_bounds` and the bound relative to r (module
    docstring), the latter the smaller of f({r}) and the bound with other rules.

    γ is taken in levels 0, 1, 2, 4, ...: for γ in (l', l] the bound uses γ >= l' + 1 and
    U_r(l) ⊇ U_r(γ), so it stays a bound. With an `incumbent`, a candidate's levels stop
    once its bound so far is below it (it stays; the levels not taken count as the last
    one + 1) or γ alone lifts it there (it goes); without one they run until γ exceeds
    every counterexample weight. Rows of r go in blocks ([block, R] matrices), in float32
    where every sum of weights is an integer below 2^24 (exact in any order, so the same
    on every machine), else float64."""
    if not p.size:
        return np.zeros(0, np.int64)
    good, bad = p.unpacked()
    neg, positive = ~p.positive, p.positive
    real = np.float32 if int(p.weight.sum()) < 2 ** 24 else np.float64
    w = p.weight.astype(real)
    weighted = bad[:, neg] * w[neg]  # [R, N]: the counterexample weight each violates
    g = weighted.sum(1)  # g(t)
    derives = good[:, positive].astype(real)  # [R, Q]
    rest = ~(good | bad)[:, positive]  # positives r neither derives nor violates
    base = (p.constant + p.length + int(p.length.min())
            + p.penalty * p.weighted(p.bad))  # [R]
    top = int(g.max(initial=0)) if incumbent is None else max(
        0, int(-(-(incumbent - int(base.min())) // p.penalty)))
    levels = [0] + [1 << k for k in range(max(top, 1).bit_length() + 1)]
    relative = np.empty(p.size, np.int64)
    for start in range(0, p.size, block):
        stop = min(start + block, p.size)
        # g_r(t) for the block's r: g(t) minus the weight r violates too
        added = g[None, :] - bad[start:stop, neg].astype(real) @ weighted.T  # [b, R]
        # each other rule t of H_r pays for itself: P * (the positives only t derives) >=
        # len(t), and beside r those are at most the ones of r's rest t derives
        fresh = (rest[start:stop].astype(real) * w[positive]) @ derives.T  # [b, R]
        added[p.penalty * fresh < p.length[None, :]] = np.inf
        floor = np.full(stop - start, np.inf)  # min over the levels done
        ceiling = np.zeros(stop - start)  # the bound beyond them: the last level + 1
        open_ = np.ones(stop - start, bool)
        below = -1
        for level in levels:
            i = np.flatnonzero(open_)
            if not i.size:
                break
            covered = ((added[i] <= level).astype(real) @ derives) > 0  # U_r(level)
            lost = (rest[start + i] & ~covered).astype(real) @ w[positive]
            floor[i] = np.minimum(floor[i], below + 1 + lost)
            below = level
            ceiling[i] = below + 1
            if incumbent is not None:  # decided: kept (floor), or out (every level to come)
                open_ &= base[start:stop] + p.penalty * floor >= incumbent
                open_ &= base[start:stop] + p.penalty * ceiling < incumbent
        relative[start:stop] = np.minimum(floor, ceiling).astype(np.int64)
    with_others = base + p.penalty * relative
    return np.maximum(cover_bounds(p), np.minimum(single_costs(p), with_others))


def eliminate(p: Problem, incumbent: int, keep=(), bounds=member_bounds,
              passes: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(rows, lower): indices of the candidates that may be in a hypothesis cheaper than
    `incumbent` (and `keep`), the bound rule (`bounds(problem, incumbent)`: `member_bounds`,
    `cover_bounds` or `relative_bounds`) applied until nothing changes (with fewer
    candidates the unions shrink and the bounds of the others rise) or `passes` times, and
    their bounds int64[len(rows)]."""
    rows = np.arange(p.size)
    lb = np.zeros(0, np.int64)
    done = 0
    while len(rows) and (passes is None or done < passes):
        lb = bounds(p.take(rows), incumbent)
        ok = (lb < incumbent) | np.isin(rows, keep)
        done += 1
        if ok.all():
            break
        rows, lb = rows[ok], lb[ok]
    return rows, lb
