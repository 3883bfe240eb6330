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
  P * T(γ) for some γ > g(r) and another rule's length.

`tests/test_learn_reduce.py` checks each against brute force.
"""

from __future__ import annotations

import numpy as np

from pomcp_jax.learn.coverage import pack
from pomcp_jax.learn.reduce import Problem

INF = np.iinfo(np.int64).max // 4


def simple_bounds(p: Problem) -> np.ndarray:
    """int64[R]: len(r) + P * w(bad[r] + the positives no candidate covers) (+ constant)."""
    never = pack(p.positive) & ~np.bitwise_or.reduce(p.good, axis=0)
    return p.constant + p.length + p.penalty * p.weighted(p.bad | never[None, :])


def _levels(p: Problem):
    """(g, order, end, union, T): g int64[R]; order: candidates by g; end[r]: the last
    position of r's level in order; union uint64[R, W]: U at each position; T int64[R]:
    T(γ) at each position (exact at the end of a level, larger before it)."""
    cex = pack(~p.positive)[None, :]
    g = p.weighted(p.bad & cex)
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


def member_bounds(p: Problem) -> np.ndarray:
    """int64[R]: for each candidate r, a lower bound on f(H) over every H of p's candidates
    that contains r (the larger of the first and the third bound of the module docstring)."""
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


def eliminate(p: Problem, incumbent: int, keep=()) -> np.ndarray:
    """Indices of the candidates that may be in a hypothesis cheaper than `incumbent`
    (and `keep`), the bound rule applied until nothing changes: with fewer candidates
    U shrinks and the bounds of the others rise."""
    rows = np.arange(p.size)
    while len(rows):
        lb = member_bounds(p.take(rows))
        ok = (lb < incumbent) | np.isin(rows, keep)
        if ok.all():
            break
        rows = rows[ok]
    return rows
