"""A lower bound on one head's selection problem from its LP relaxation with cover cuts, and
a bound per candidate from the LP's reduced costs (reduced-cost fixing).

The relaxation of `reduce.Problem` (x_r in [0, 1] per candidate, z_e in [0, 1] per example,
1: lost), minimising sum len x + P sum w z, with rows

    z_e + sum of x_r over the rules r deriving e            >= 1   (each positive e)
    z_n - x_r                                               >= 0   (r violates n)
    z_e + z_n + sum of x_r over the r deriving e that keep n >= 1   (a cover cut)

each valid for every hypothesis H (as 0/1 vectors): H loses e or derives it; a rule of H
that violates n loses n; H loses e, or covers it with a rule that keeps n, or else every
rule of H deriving e violates n. Near-duplicate rules share a positive fractionally and pay
a counterexample they all violate a fraction; the cover cut charges it in full. The rows
are added in rounds, those the last solution violates (the pair rows, and per positive the
`per_positive` most violated cuts), until none is (the LP optimum over every such row).

The bound is the Lagrangian of a round's duals y >= 0, b.y + sum_j min(0, d_j), d = c - A^T y,
in integers (y scaled by 2^24 and floored), so it holds whatever the solver's tolerance; an
H that holds r pays d_r in full, so b.y + sum_j min(0, d_j) + max(0, d_r) bounds every H
holding r: where that reaches a known hypothesis's cost, r is in no cheaper one.
`benchmarks/open_heads.py` runs the same rounds with HiGHS's own module (it keeps the basis
between rounds, for long runs); here scipy's `linprog` solves each round from scratch.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from scipy import sparse

from pomcp_jax.learn.reduce import Problem

SCALE = 1 << 24  # duals in units of 2^-24: exact integer arithmetic for the bound


@dataclasses.dataclass(frozen=True)
class CutLP:
    """bound: a proven lower bound on f(H) over every H of the problem; members: int64[R],
    one over every H holding each candidate; support: the candidates with x_r > 0 in the
    last LP; rounds: LPs solved; complete: the last LP violated no pair row or cover cut."""

    bound: int
    members: np.ndarray
    support: np.ndarray
    rounds: int
    complete: bool


class Rows:
    """The rows A v >= b of the relaxation so far (v = x then z), as index and coefficient
    lists, in the order they were added (the solver's row order)."""

    def __init__(self, columns: int):
        self.columns = columns
        self.index: list[np.ndarray] = []
        self.coef: list[np.ndarray] = []
        self.rhs: list[float] = []

    def add(self, index: list[np.ndarray], coef: list[np.ndarray], rhs) -> None:
        self.index.extend(index)
        self.coef.extend(coef)
        self.rhs.extend(rhs)

    def cover(self, index: list[np.ndarray]) -> None:
        """Rows "the sum of these variables >= 1"."""
        self.add(index, [np.ones(len(i)) for i in index], np.ones(len(index)))

    def pairs(self, index: list[np.ndarray]) -> None:
        """Rows z_n - x_r >= 0, each given as [z_n's column, x_r's column]."""
        self.add(index, [np.array([1.0, -1.0])] * len(index), np.zeros(len(index)))

    def matrix(self, dtype=np.float64) -> sparse.csr_matrix:
        lengths = [len(i) for i in self.index]
        return sparse.csr_matrix(
            (np.concatenate(self.coef).astype(dtype),
             (np.repeat(np.arange(len(lengths)), lengths), np.concatenate(self.index))),
            shape=(len(lengths), self.columns))


def first_rows(good: np.ndarray, positive: np.ndarray) -> Rows:
    """The relaxation's rows before any round: one cover row per positive."""
    r, e = good.shape
    rows = Rows(r + e)
    rows.cover([np.append(np.flatnonzero(good[:, i]), r + i) for i in np.flatnonzero(positive)])
    return rows


def lagrangian(rows: Rows, cost: np.ndarray, duals: np.ndarray) -> tuple[int, np.ndarray]:
    """(b.y + sum_j min(0, d_j), d) in units of 1/SCALE for the row duals `duals` (floats,
    clipped at 0 and floored to integers: any y >= 0 gives a valid bound)."""
    y = np.floor(np.maximum(np.asarray(duals), 0) * SCALE).astype(np.int64)
    reduced = cost * SCALE - rows.matrix(np.int64).T @ y
    return int(np.asarray(rows.rhs, np.int64) @ y) + int(np.minimum(reduced, 0).sum()), reduced


def bounds_of(lag: int, reduced: np.ndarray, r: int, constant: int) -> tuple[int, np.ndarray]:
    """(the bound, the candidates' bounds) of a Lagrangian value (the optimum is an
    integer: rounded up)."""
    return (-(-lag // SCALE) + constant,
            -(-(lag + np.maximum(reduced[:r], 0)) // SCALE) + constant)


def separate(good: np.ndarray, bad: np.ndarray, positive: np.ndarray, x: np.ndarray,
             z: np.ndarray, per_positive: int = 3) -> tuple[list, list]:
    """The rows the LP solution (x, z) violates: pair rows ([z_n's column, x_r's column])
    and per positive the `per_positive` most violated cover cuts (their columns)."""
    r = good.shape[0]
    positives = np.flatnonzero(positive)
    used = np.flatnonzero(x > 1e-9)
    rule, example = np.nonzero(bad[used] & (z < x[used, None] - 1e-7))
    pairs = [np.array([r + j, used[i]]) for i, j in zip(rule, example)]
    derive = good[used][:, positives].T * x[used]  # [Q, used]
    short = (1 - z[positives] - derive.sum(1))[:, None] + derive @ bad[used] - z
    short[np.arange(len(positives)), positives] = -1
    top = np.argsort(-short, axis=1, kind="stable")[:, :per_positive]
    cuts = [np.concatenate([np.flatnonzero(good[:, i] & ~bad[:, j]), [r + i, r + j]])
            for k, i in enumerate(positives) for j in top[k] if short[k, j] > 1e-6]
    return pairs, cuts


def solve(p: Problem, max_rounds: int = 40, per_positive: int = 3,
          deadline: float | None = None) -> CutLP:
    """The rounds of the module docstring on problem `p`, at most `max_rounds` LPs (and
    none started after `deadline`, a `time.perf_counter()` value); the best round's bounds."""
    from scipy.optimize import linprog

    good, bad = p.unpacked()
    r = good.shape[0]
    cost = np.concatenate([p.length, p.penalty * p.weight]).astype(np.int64)
    rows = first_rows(good, p.positive)
    best, members, support = -(1 << 62), np.zeros(r, np.int64), np.zeros(0, np.int64)
    for round_ in range(1, max_rounds + 1):
        a = rows.matrix()
        res = linprog(cost.astype(np.float64), A_ub=-a, b_ub=-np.asarray(rows.rhs),
                      bounds=(0, 1), method="highs")
        if res.status != 0:  # no optimum (numerical trouble): keep the bounds so far
            return CutLP(best, members, support, round_, False)
        lag, reduced = lagrangian(rows, cost, -res.ineqlin.marginals)
        bound, per_candidate = bounds_of(lag, reduced, r, p.constant)
        if bound > best:
            best, members = bound, per_candidate
        x, z = res.x[:r], res.x[r:]
        support = np.flatnonzero(x > 1e-9)
        pairs, cuts = separate(good, bad, p.positive, x, z, per_positive)
        if not pairs and not cuts:
            return CutLP(best, members, support, round_, True)
        if deadline is not None and time.perf_counter() >= deadline:
            break
        if pairs:
            rows.pairs(pairs)
        if cuts:
            rows.cover(cuts)
    return CutLP(best, members, support, round_, False)
