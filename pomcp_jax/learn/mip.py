"""The optimum of one head's selection problem over a set of candidates: HiGHS's branch and
bound on the cut LP's rows, with the pair rows its solutions violate added lazily.

The model is `cut_lp`'s relaxation (x_r per candidate, z_e in [0, 1] per example, 1: lost,
minimising sum len x + P sum w z) with its rows at the end of the rounds, x_r binary for the
candidates given and fixed at 0 for the others. Every row is valid for every hypothesis, so
every H of those candidates, with z its lost examples, is a solution of cost f(H): the model's
optimum is at most theirs. Its rows hold a cover row per positive (an H with no rule
deriving e loses it) but only the pair rows z_n >= x_r that the LP's solutions violated
(all of them are millions), so a solution H* may pay less than f(H*): then the pair rows
H* violates are added and the MIP runs again, from the best hypothesis so far. Where it
ends at a solution whose objective is f(H*), H* is the optimum over those candidates.
(One row per violated example instead, K_n z_n >= the sum of the K_n x_r violating n with
z_n binary, makes the first MIP exact, but it adds half the nonzeros again: on `exit` of
half the issue's trace its bound was at 208.2 after 825 s, the lazy MIP's at 209.9 after
462 s.)

The objective is an integer; HiGHS stops where its dual bound is within `ABSOLUTE_GAP` (half
a unit) of its incumbent, which then is optimal: a better integer solution would lie below
the dual bound. HiGHS's node bounds are floating point, to its tolerances (1e-7 on the
reduced costs): a wrong proof would need an error of half a unit in the objective, which no
check here excludes, unlike clingo's (integer) proofs; results name the method
(`proof: "mip"`).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from pomcp_jax.learn.cut_lp import Rows, send_rows
from pomcp_jax.learn.reduce import Problem

ABSOLUTE_GAP = 0.5  # of an integer objective: a proof with half a unit to spare


@dataclasses.dataclass(frozen=True)
class MIP:
    """chosen: rows of the problem (the best hypothesis found, or the start); cost: its f;
    proven: it is optimal over the candidates given; lower: a lower bound on f(H) over every
    H of those candidates (HiGHS's dual bound rounded up; at most `cost`); rounds: MIPs
    run; nodes: branch-and-bound nodes over all of them."""

    chosen: tuple[int, ...]
    cost: int
    proven: bool
    lower: int
    rounds: int
    nodes: int


def solve(p: Problem, rows: Rows, candidates: np.ndarray, start: tuple[int, ...],
          deadline: float | None = None, node_limit: int | None = None,
          max_rounds: int = 50) -> MIP:
    """The module docstring's MIP over `candidates` (rows of `p`; `start`, a hypothesis of
    them, is the first incumbent) on the rows `rows` (a `cut_lp.Rows` of `p`'s columns:
    they gain the pair rows added here), until proven, `max_rounds` MIPs, the time reaches
    `deadline` (a `time.perf_counter()` value) or, where given, `node_limit` nodes in all
    (work that does not depend on the clock)."""
    import highspy

    good, bad = p.unpacked()
    r, e = good.shape
    cost = np.concatenate([p.length, p.penalty * p.weight]).astype(np.float64)
    upper = np.zeros(r + e)
    upper[candidates] = 1
    upper[r:] = 1
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("mip_abs_gap", ABSOLUTE_GAP)
    h.addCols(r + e, cost, np.zeros(r + e), upper, 0, np.zeros(r + e, np.int32),
              np.zeros(0, np.int32), np.zeros(0))
    binary = np.asarray(candidates, np.int32)
    h.changeColsIntegrality(len(binary), binary,
                            np.full(len(binary), highspy.HighsVarType.kInteger))
    sent = 0  # rows of `rows` already in the model
    best, best_cost = tuple(start), p.cost(start)
    lower, nodes = p.constant, 0

    def stop(rounds: int) -> MIP:
        return MIP(best, best_cost, False, min(lower, best_cost), rounds, nodes)

    for round_ in range(1, max_rounds + 1):
        if node_limit is not None:
            if nodes >= node_limit:
                return stop(round_ - 1)
            h.setOptionValue("mip_max_nodes", int(node_limit - nodes))
        if deadline is not None:
            left = deadline - time.perf_counter()
            if left <= 0:
                return stop(round_ - 1)
            h.setOptionValue("time_limit", h.getRunTime() + left)  # it counts every run
        sent = send_rows(h, rows, sent)
        incumbent = highspy.HighsSolution()
        values = np.zeros(r + e)
        values[list(best)] = 1
        values[r:] = p.lost(best)
        incumbent.col_value = values.tolist()
        incumbent.value_valid = True
        h.setSolution(incumbent)
        h.run()
        info = h.getInfo()
        nodes += max(int(info.mip_node_count), 0)
        if np.isfinite(info.mip_dual_bound):  # it holds for the rows so far: every H meets them
            lower = max(lower, int(np.ceil(info.mip_dual_bound - 1e-6)) + p.constant)
        x = np.asarray(h.getSolution().col_value)
        if len(x) != r + e:
            return stop(round_)
        found = tuple(int(i) for i in np.flatnonzero(x[:r] > 0.5))
        if (found_cost := p.cost(found)) < best_cost:
            best, best_cost = found, found_cost
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return stop(round_)  # a limit: the rows are not what stopped it
        if abs(found_cost - (info.objective_function_value + p.constant)) < ABSOLUTE_GAP:
            return MIP(found, found_cost, True, found_cost, round_, nodes)
        # the pair rows the solution pays less than: z_n below x_r = 1, r violating n
        z = x[r:]
        missing = [np.array([r + n, j]) for j in found
                   for n in np.flatnonzero(bad[j] & (z < 0.5))]
        if not missing:  # numerical trouble: the next MIP would be this one
            return stop(round_)
        rows.pairs(missing)
    return stop(max_rounds)
