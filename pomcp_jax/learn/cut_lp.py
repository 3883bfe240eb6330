"""A lower bound on one head's selection problem from its LP relaxation with cover cuts, and
a bound per candidate from the LP's reduced costs (reduced-cost fixing).

The relaxation of `reduce.Problem` (x_r in [0, 1] per candidate, z_e in [0, 1] per example,
1: lost), minimising sum len x + P sum w z, with rows

    z_e + sum of x_r over the rules r deriving e            >= 1   (each positive e)
    z_n - x_r                                               >= 0   (r violates n)
    z_e + sum of z_n, n in N + sum of x_r over the r deriving e
                               that violate no example of N >= 1   (a cover cut, N a set)

each valid for every hypothesis H (as 0/1 vectors): H loses e or derives it; a rule of H
that violates n loses n; H loses e, or covers it with a rule that violates nothing in N,
or else every rule of H deriving e violates some n of N, which H then loses. Near-duplicate
rules share a positive fractionally and pay a counterexample they all violate a fraction;
the cover cut with N = {n} charges it in full. Rules that each violate their own few
counterexamples share a positive the same way and pay only a fraction of each; a cover cut
whose N hits all of them charges the sum. The rows are added in rounds, those the last
solution violates (at most `MAX_PAIRS` pair rows, the most violated; per positive the
`per_positive` most violated cuts with one n, and the cut whose N is picked greedily, each
n the one that takes the most x off the rules deriving e still in the sum, minus its z_n),
until none is. Without the cuts of larger N the LP of `east` on the issue's trace at
--fraction 0.5 is at 185 after 17 rounds (and still adding rows; the optimum is 205); with
them it is 205 after 7. The cuts carry the bound, not the pair rows: a round's solution
violates 12,000-19,000 of those, and with all of them in, the LPs of the issue's trace take
85.9 s to `east`'s optimum and 691.9 s to `exit`'s; with at most 300 a round, 25.1 s and
119.6 s (side by side), in one round more or five fewer.

The bound is the Lagrangian of a round's duals y >= 0, b.y + sum_j min(0, d_j), d = c - A^T y,
in integers (y scaled by 2^24 and floored), so it holds whatever the solver's tolerance; an
H that holds r pays d_r in full, so b.y + sum_j min(0, d_j) + max(0, d_r) bounds every H
holding r: where that reaches a known hypothesis's cost, r is in no cheaper one, and the
later rounds leave it out (fixed at 0).
Each round's LP is solved by HiGHS: through its own module where it is installed (the
`prove` extra; it keeps the basis between rounds), else through scipy's `linprog`, from
scratch each round.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from scipy import sparse

from pomcp_jax.learn.reduce import Problem

SCALE = 1 << 24  # duals in units of 2^-24: exact integer arithmetic for the bound
# pair rows a round adds at most: the cover cuts carry the bound, and every pair row makes
# the LP larger and more degenerate (module docstring)
MAX_PAIRS = 300


@dataclasses.dataclass(frozen=True)
class CutLP:
    """bound: a proven lower bound on f(H) over every H of the problem; members: int64[R],
    one over every H holding each candidate; support: the candidates with x_r > 0 in the
    last LP; rounds: LPs solved; complete: the last LP violated no pair row or cover cut,
    or its bound reached the cheapest hypothesis known (which is then optimal);
    rounded/rounded_cost: the cheapest of the rounds' solutions rounded (the candidates
    with x_r >= 1/2) and its f: where the LP's optimum is integral, the optimum; rows: the
    rows at the end (each valid for every H: `mip` goes on from them)."""

    bound: int
    members: np.ndarray
    support: np.ndarray
    rounds: int
    complete: bool
    rounded: tuple[int, ...] = ()
    rounded_cost: int = 1 << 62
    rows: Rows | None = None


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

    def drop(self, rows: np.ndarray) -> None:
        """Removes rows (sorted indices)."""
        gone = set(rows.tolist())
        for name in ("index", "coef", "rhs"):
            setattr(self, name, [v for i, v in enumerate(getattr(self, name)) if i not in gone])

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


def lagrangian(a: sparse.csr_matrix, rhs: np.ndarray, cost: np.ndarray, duals: np.ndarray,
               free: np.ndarray | None = None) -> tuple[int, np.ndarray]:
    """(b.y + sum_j min(0, d_j), d) in units of 1/SCALE for the rows A v >= b (`a`, int64,
    and `rhs`) and their duals `duals` (floats, clipped at 0 and floored to integers: any
    y >= 0 gives a valid bound); the sum over the columns `free` (bool, all by default):
    the others are fixed at 0."""
    y = np.floor(np.maximum(np.asarray(duals), 0) * SCALE).astype(np.int64)
    reduced = cost * SCALE - a.T @ y
    negative = np.minimum(reduced, 0)
    if free is not None:
        negative = negative[free]
    return int(rhs.astype(np.int64) @ y) + int(negative.sum()), reduced


def bounds_of(lag: int, reduced: np.ndarray, r: int, constant: int) -> tuple[int, np.ndarray]:
    """(the bound, the candidates' bounds) of a Lagrangian value (the optimum is an
    integer: rounded up)."""
    return (-(-lag // SCALE) + constant,
            -(-(lag + np.maximum(reduced[:r], 0)) // SCALE) + constant)


def separate(good: np.ndarray, bad: np.ndarray, positive: np.ndarray, x: np.ndarray,
             z: np.ndarray, per_positive: int = 3, max_pairs: int | None = MAX_PAIRS
             ) -> tuple[list, list]:
    """The rows the LP solution (x, z) violates: pair rows ([z_n's column, x_r's column]),
    at most `max_pairs` (the most violated; None: all), and cover cuts (their columns): per
    positive the `per_positive` most violated with one n, and the greedy one of larger N
    (module docstring)."""
    r = good.shape[0]
    positives = np.flatnonzero(positive)
    used = np.flatnonzero(x > 1e-9)
    rule, example = np.nonzero(bad[used] & (z < x[used, None] - 1e-7))
    if max_pairs is not None and len(rule) > max_pairs:
        most = np.argsort(z[example] - x[used[rule]], kind="stable")[:max_pairs]
        rule, example = rule[most], example[most]
    pairs = [np.array([r + j, used[i]]) for i, j in zip(rule, example)]
    derive = good[used][:, positives].T * x[used]  # [Q, used]
    short = (1 - z[positives] - derive.sum(1))[:, None] + derive @ bad[used] - z
    short[np.arange(len(positives)), positives] = -1
    top = np.argsort(-short, axis=1, kind="stable")[:, :per_positive]
    cuts = [np.concatenate([np.flatnonzero(good[:, i] & ~bad[:, j]), [r + i, r + j]])
            for k, i in enumerate(positives) for j in top[k] if short[k, j] > 1e-6]
    for i in positives:
        deriving = used[good[used, i]]
        hit = greedy_hitting_set(bad[deriving], x[deriving], z, i)
        if len(hit) > 1:
            keep = good[:, i] & ~bad[:, hit].any(1)
            cuts.append(np.concatenate([np.flatnonzero(keep), [r + i], r + hit]))
    return pairs, cuts


def greedy_hitting_set(violates: np.ndarray, x: np.ndarray, z: np.ndarray, e: int
                       ) -> np.ndarray:
    """The N of positive e's greedy cover cut, where it is violated (else empty): rows
    `violates` bool[D, E] and `x` float[D] are the rules deriving e in the LP's support.
    Each step adds the n that lowers z_e + sum of z over N + the x of the rules that violate
    nothing in N the most, while one lowers it."""
    left = np.ones(len(x), bool)
    lhs = z[e] + x.sum()
    chosen: list[int] = []
    while left.any():
        # only an n that hits a rule left: one that hits none gains -z_n, which is positive
        # where the solver's z_n is a little below 0 (within its tolerance), and would be
        # chosen forever
        rest = violates[left]
        gain = np.where(rest.any(0), x[left] @ rest - z, -np.inf)
        n = int(np.argmax(gain))
        if gain[n] <= 1e-9:
            break
        chosen.append(n)
        lhs -= gain[n]
        left &= ~violates[:, n]
    return np.array(chosen if lhs < 1 - 1e-6 else [], np.int64)


class ScipyLP:
    """The rounds' LPs with scipy's `linprog` (HiGHS inside; scipy comes with jax): each
    solved from scratch."""

    name = "scipy"

    def __init__(self, cost: np.ndarray):
        self.cost = cost.astype(np.float64)
        self.upper = np.ones(len(cost))

    def solve(self, rows: Rows, seconds: float | None):
        """(values, row duals) at the optimum of the rows so far, or None (no optimum within
        `seconds`, or numerical trouble)."""
        from scipy.optimize import linprog

        res = linprog(self.cost, A_ub=-rows.matrix(), b_ub=-np.asarray(rows.rhs),
                      bounds=np.stack([np.zeros_like(self.upper), self.upper], 1),
                      method="highs",
                      options={} if seconds is None else {"time_limit": seconds})
        return (res.x, -res.ineqlin.marginals) if res.status == 0 else None

    def drop(self, rows: np.ndarray) -> None:
        """Nothing to do: each solve takes the rows as they are then."""

    def fix(self, columns: np.ndarray) -> None:
        """Fixes these columns at 0."""
        self.upper[columns] = 0


class HighsLP:
    """The same with HiGHS's own module (`pip install highspy`, the `prove` extra): one
    model kept between rounds, the new rows added to it, each LP warm-started from the last
    basis (`exit` of the issue's trace, its first seven LPs without purging idle rows: 213 s,
    scipy's 426 s)."""

    name = "highspy"

    def __init__(self, cost: np.ndarray):
        import highspy

        self.highspy = highspy
        self.h = h = highspy.Highs()
        h.setOptionValue("output_flag", False)
        n = len(cost)
        h.addCols(n, cost.astype(np.float64), np.zeros(n), np.ones(n), 0,
                  np.zeros(n, np.int32), np.zeros(0, np.int32), np.zeros(0))
        self.sent = 0  # rows of `rows` already in the model

    def solve(self, rows: Rows, seconds: float | None):
        h = self.h
        self.sent = send_rows(h, rows, self.sent)
        # HiGHS's time limit counts every run of the model
        h.setOptionValue("time_limit", np.inf if seconds is None
                         else h.getRunTime() + seconds)
        h.run()
        if h.getModelStatus() != self.highspy.HighsModelStatus.kOptimal:
            return None
        solution = h.getSolution()
        return np.asarray(solution.col_value), np.asarray(solution.row_dual)

    def drop(self, rows: np.ndarray) -> None:
        self.h.deleteRows(len(rows), rows.astype(np.int32))
        self.sent -= len(rows)

    def fix(self, columns: np.ndarray) -> None:
        zeros = np.zeros(len(columns))
        self.h.changeColsBounds(len(columns), columns.astype(np.int32), zeros, zeros)


def send_rows(h, rows: Rows, sent: int) -> int:
    """Adds the rows of `rows` from index `sent` on to the HiGHS model `h` (a
    `highspy.Highs`); returns the rows it then has of `rows`."""
    index = rows.index[sent:]
    if index:
        starts = np.cumsum([0] + [len(i) for i in index[:-1]]).astype(np.int32)
        h.addRows(len(index), np.asarray(rows.rhs[sent:], np.float64),
                  np.full(len(index), np.inf), int(sum(map(len, index))), starts,
                  np.concatenate(index).astype(np.int32),
                  np.concatenate(rows.coef[sent:]).astype(np.float64))
    return len(rows.index)


def lp_solver(name: str | None = None):
    """The LP class: "highspy", "scipy", or None: highspy where it is installed."""
    if name is None:
        try:
            import highspy  # noqa: F401
        except ImportError:
            return ScipyLP
        return HighsLP
    return {"highspy": HighsLP, "scipy": ScipyLP}[name]


def solve(p: Problem, max_rounds: int = 60, per_positive: int = 3,
          max_pairs: int | None = MAX_PAIRS, deadline: float | None = None,
          solver: str | None = None, log=None, idle_rounds: int = 2, known: int | None = None,
          stall_rounds: int | None = None) -> CutLP:
    """The rounds of the module docstring on problem `p`, at most `max_rounds` LPs, none
    running past `deadline` (a `time.perf_counter()` value), with `lp_solver(solver)`;
    the best round's bounds. `log(round, LP value, bound, pair rows, cuts, candidates
    free)` after each.
    A pair row or cut that has been slack with a zero dual for `idle_rounds` LPs in a row
    leaves the LP (most pair rows end up so, and they make the LP large); the bound of a
    round holds with whichever valid rows it had, and separation adds a row back where a
    later solution violates it.
    Reduced-cost fixing runs in the rounds: a candidate whose bound reaches the cheapest
    hypothesis known (`known`, f of the empty H, the rounded solutions) is fixed at 0, and
    the later rounds solve the problem without it (their cuts leave it out, which makes
    them stronger). Every H holding a fixed candidate costs at least that hypothesis, so
    min(its cost, a later bound) bounds every H: `bound` and `members` are clipped so.
    Where `stall_rounds` is given, the rounds also stop once the bound has not risen for
    that many LPs (a branch and bound goes on from there faster: `mip`)."""
    if max_pairs is not None and max_pairs < 1:
        raise ValueError(f"max_pairs must be at least 1 (or None), not {max_pairs}: the "
                         "rounds end where a solution violates no row they would add")
    good, bad = p.unpacked()
    r = good.shape[0]
    cost = np.concatenate([p.length, p.penalty * p.weight]).astype(np.int64)
    rows = first_rows(good, p.positive)
    first = len(rows.rhs)  # the positives' rows always stay
    idle = np.zeros(0, np.int64)  # per later row: the LPs in a row it was idle
    lp = lp_solver(solver)(cost)
    best, members, support = -(1 << 62), np.zeros(r, np.int64), np.zeros(0, np.int64)
    risen = 0  # the round the bound last rose in
    rounded, rounded_cost = (), p.cost(())
    free = np.ones(r + len(p.weight), bool)  # the columns not fixed at 0
    free_rules = free[:r]  # a view: only candidates are ever fixed
    live = good  # good of the candidates not fixed (the cuts leave the others out)

    def incumbent() -> int:
        return rounded_cost if known is None else min(known, rounded_cost)

    def result(rounds: int, complete: bool) -> CutLP:
        top = incumbent()
        return CutLP(min(best, top), np.minimum(members, top), support, rounds, complete,
                     rounded, rounded_cost, rows)

    for round_ in range(1, max_rounds + 1):
        left = None if deadline is None else deadline - time.perf_counter()
        solved = None if left is not None and left <= 0 else lp.solve(rows, left)
        if solved is None:  # out of time, or no optimum: keep the bounds so far
            return result(round_ - 1, False)
        values, duals = solved
        a, rhs = rows.matrix(np.int64), np.asarray(rows.rhs)  # the rows this LP had
        lag, reduced = lagrangian(a, rhs, cost, duals, free)
        bound, per_candidate = bounds_of(lag, reduced, r, p.constant)
        x, z = values[:r], values[r:]
        support = np.flatnonzero(x > 1e-9)
        chosen = tuple(int(i) for i in np.flatnonzero(x >= 0.5))
        if (chosen_cost := p.cost(chosen)) < rounded_cost:
            rounded, rounded_cost = chosen, chosen_cost
        if bound > best:
            best, risen = bound, round_
            members[free_rules] = per_candidate[free_rules]
        fixed = np.flatnonzero(free_rules & (members >= incumbent()))
        if fixed.size:
            free[fixed] = False
            lp.fix(fixed)
            live = good & free_rules[:, None]
        proven = best >= incumbent()  # that hypothesis is optimal: nothing left to cut
        pairs, cuts = ([], []) if proven else separate(live, bad, p.positive, x, z,
                                                       per_positive, max_pairs)
        if log:
            log(round_, float(cost @ values) + p.constant, best, len(pairs), len(cuts),
                int(free_rules.sum()))
        if not pairs and not cuts:
            return result(round_, True)
        if stall_rounds is not None and round_ - risen >= stall_rounds:
            return result(round_, False)
        slack = a[first:] @ values - rhs[first:]
        idle = np.where((slack > 1e-9) & (np.asarray(duals[first:]) <= 1e-12), idle + 1, 0)
        gone = np.flatnonzero(idle >= idle_rounds)
        if gone.size:
            rows.drop(first + gone)
            lp.drop(first + gone)
            idle = np.delete(idle, gone)
        idle = np.concatenate([idle, np.zeros(len(pairs) + len(cuts), np.int64)])
        if pairs:
            rows.pairs(pairs)
        if cuts:
            rows.cover(cuts)
    return result(max_rounds, False)
