"""The optimum of one head's selection problem over every candidate, with a proof or a gap.

No candidate is left out because of its rank. The exact reductions of `reduce` run first;
then a known hypothesis (greedy + local search over the best single rules) gives a cost F,
and every candidate whose lower bound over all hypotheses containing it reaches F is out
(`bounds.eliminate`): first the bounds that cost R E, on every example; then the
candidates left go on their merged examples with the conflicting pairs netted out (the
same cost for every H of them), and the covering bounds (R Q per level) run in rounds on
the relaxation of `reduce.relax_conflicts` (no H costs more there, so its bounds hold);
where the problem is small enough, the bounds relative to each candidate (R^2 E) follow,
and dominance by the strongest candidates. clingo then solves a *pool* of the best single
rules (quick: a better known hypothesis, and the proof where little is left), then one of
everything left, each warm-started from the best hypothesis so far. The optimum is proven
when no candidate is left or clingo exhausts a pool that holds every candidate still
left: any cheaper H would have to use a candidate outside it. Where that leaves a gap and
`search` is asked to (`prove_lp`), the cut LP follows (`with_cut_lp`), in the time left: its
bound holds for every H, and where its reduced costs keep no candidate, or a branch and
bound over the candidates they keep (`mip`, with highspy; else clingo) ends, the best
hypothesis is proven optimal.

Otherwise (time limit) the answer is the best hypothesis found and a proven lower bound:

    bound = min(F, max(threshold bound, min(pool bound, min over the rest of their bounds),
                       min(f(empty H), min over everything left of its bound)))

where the pool bound is clingo's (core-guided search, `usc`, raises one as it goes; the
optimum when it finished; the cut LP's where it ran), the rest are the candidates left
outside that pool (the larger of the two pools' min(...) is kept), the threshold bound is
`bounds.threshold_bound` of the relaxation and a candidate's bound is the one that kept it
(`bounds.cover_bounds`, or `bounds.relative_bounds` where they ran). gap = F - bound.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from pomcp_jax.learn import bounds as B
from pomcp_jax.learn import cut_lp, mip
from pomcp_jax.learn import reduce as R
from pomcp_jax.learn import select as S

STALL_ROUNDS = 5  # the cut LP's rounds without a rise in its bound before the MIP takes over
MIP_NODES = 5_000  # branch-and-bound nodes of the MIPs of a head under a conflict limit
# seconds of clingo's first pool at most where the cut LP follows on the clock: the pool only
# seeds the LP's known cost, and the LP's rounded solutions find the optima themselves
LP_FIRST_POOL = 1.0


@dataclasses.dataclass(frozen=True)
class Proof:
    """The answer for one head.

    chosen: candidate ids (space indices) of the best hypothesis found; cost: its f (in
    P * uncovered + length units); bound: a proven lower bound on the optimum over the whole
    candidate space; optimal: bound == cost; proof: how that was shown ("bounds": the
    reductions and bounds; "clingo": clingo exhausted a pool; "lp": the cut LP's bounds;
    "mip": HiGHS's branch and bound, `mip`) or None; sizes: candidates left after each
    reduction (ordered); pool: candidates clingo (or the MIP) was given last; seconds: wall
    seconds per stage.
    """

    chosen: tuple[int, ...]
    cost: int
    bound: int
    optimal: bool
    proof: str | None
    sizes: dict
    pool: int
    seconds: dict

    @property
    def gap(self) -> int:
        return self.cost - self.bound


@dataclasses.dataclass(frozen=True)
class Prepared:
    """A head after the reductions and the bound, before the search.

    source: the paying, distinct candidates on every example (for reports); p: the
    candidates still left (bound and dominance) on their merged examples, conflicting pairs
    netted out (`reduce.cancel_conflicts`): every H of them costs the same in p as in
    source; lower: int64[left] a lower bound on f(H) over every H of p that holds each
    candidate; floor: one over every non-empty H of p; order: p's rows, best single rule
    first; best/cost: the known hypothesis (rows of p) and its f."""

    source: R.Problem
    p: R.Problem
    lower: np.ndarray
    floor: int
    order: np.ndarray
    best: tuple[int, ...]
    cost: int
    sizes: dict
    seconds: dict

    @property
    def left(self) -> int:
        return self.p.size

    def bound(self, cost: int, pooled: int = 0) -> int:
        """A lower bound on the optimum over the whole space, given the best cost found and
        a pool bound `pooled` (the module docstring's formula): a non-empty H holds some
        candidate left, so it costs at least that one's bound. Needs a candidate left."""
        members = min(self.p.cost(()), int(self.lower.min()))
        return min(cost, max(self.floor, pooled, members))


def prepare(p: R.Problem, greedy_pool: int = 1024, greedy_cells: int = 3_000_000,
            anchors: int = 64, max_dominance: int = 2048,
            max_relative: int = 2048, relative_cells: int = 20_000_000_000,
            rounds_until: int = 8, cover_cells: int = 60_000_000) -> Prepared:
    """The exact reductions, a known hypothesis and the bound rule (module docstring).
    The known hypothesis is greedy's over the `greedy_pool` best single rules (1,024: on the
    issue's trace `east` costs 784 from there, 848 from 256, 766 from 4,096 at 4x the time),
    fewer where pool x examples would pass `greedy_cells` (greedy scans bool[pool, E]).
    After the cheap bounds, the candidates left go on their merged examples with the
    conflicting pairs netted out; the covering bounds then run on the relaxation of
    `reduce.relax_conflicts` (it costs no more than p for any H, so its bounds hold for
    p), each round on the candidates the last one left, until a round drops fewer than
    1/`rounds_until` of them. Both are skipped where candidates left x positive examples
    passes `cover_cells` (6e7: on the issue's trace every head is below, on 1000 episodes
    `east` and `target` are above, with gaps of thousands: the rounds would take most of
    the budget and prove nothing); the gate also bounds the relaxation's bool[Q, R] (60 MB).
    The bounds relative to each candidate (`bounds.relative_bounds`, R^2 E) follow where
    at most `max_relative` candidates are left and left^2 x examples is at most
    `relative_cells`: fixed sizes, not the clock, so that the result does not depend on the
    machine's load. Dominance by the `anchors` strongest candidates is checked only when at
    most `max_dominance` candidates are left (a proof is then within reach; it costs R W
    per anchor)."""
    t0 = time.perf_counter()
    sizes = {"candidates": p.size}
    p = R.drop_unpaying(p)
    sizes["paying"] = p.size
    source = p = R.merge_identical(p)
    sizes["distinct"] = p.size
    seconds = {"reduce": time.perf_counter() - t0}
    empty = p.cost(())
    if not p.size:
        sizes["left"] = 0
        none = np.zeros(0, np.int64)
        return Prepared(source, p, none, empty, none, (), empty, sizes,
                        {**seconds, "bound": 0.0})
    # a known hypothesis: greedy (+ local search) over the best single rules
    t1 = time.perf_counter()
    single = B.single_costs(p)
    pool = max(64, min(greedy_pool, greedy_cells // max(len(p.weight), 1)))
    top = np.argsort(single, kind="stable")[:pool]
    good, bad = p.take(top).unpacked()
    start = [int(top[i]) for i in S.greedy(good, bad, p.positive, p.weight,
                                            p.length[top], penalty=p.penalty)]
    best, cost = ((), empty) if p.cost(start) >= empty else (tuple(start), p.cost(start))
    # the cheap bounds on every example, then the candidates left on their own examples
    rows, lower = B.eliminate(p, cost, keep=best)
    sizes["bounded"] = len(rows)

    def restrict(q: R.Problem, kept: np.ndarray):  # (problem, known rules, single costs)
        nonlocal best, single
        best = tuple(int(i) for i in np.flatnonzero(np.isin(kept, best)))
        single = single[kept]
        return R.merge_examples(q.take(kept), net_conflicts=True)

    if len(rows) * int(p.positive.sum()) > cover_cells:  # no proof in reach: keep the time
        best = tuple(int(i) for i in np.flatnonzero(np.isin(rows, best)))
        p, single = p.take(rows), single[rows]
        relaxed = p
    else:
        p = restrict(p, rows)
        relaxed = R.relax_conflicts(p)
    while p.size and relaxed is not p:  # rounds of the covering bounds (R Q per level)
        kept, lower = B.eliminate(relaxed, cost, best, B.cover_bounds, passes=1)
        dropped = p.size - len(kept)
        if dropped:
            p = restrict(p, kept)
            relaxed = R.relax_conflicts(p)
        sizes["covered"] = p.size
        if dropped * rounds_until < p.size + dropped:  # a round that drops little: stop
            break
    if 0 < p.size <= max_relative and p.size ** 2 * len(relaxed.weight) <= relative_cells:
        kept, lower = B.eliminate(relaxed, cost, best, B.relative_bounds)
        if len(kept) < p.size:
            p = restrict(p, kept)
            relaxed = R.relax_conflicts(p)
        sizes["relative"] = p.size
    if p.size <= max_dominance:  # it only matters where a proof is within reach
        strong = np.argsort(single, kind="stable")[:anchors]
        dom = R.dominated(p, strong) & ~np.isin(np.arange(p.size), best)
        if dom.any():
            lower = lower[~dom]
            p = restrict(p, np.flatnonzero(~dom))
            relaxed = R.relax_conflicts(p)
    sizes["left"] = p.size
    floor = B.threshold_bound(relaxed)
    seconds["bound"] = time.perf_counter() - t1
    order = np.argsort(single, kind="stable")
    return Prepared(source, p, lower, floor, order, best, cost, sizes, seconds)


def _second_pool(k: int, deadline: float, conflicts: int | None, conflict_pool: int) -> bool:
    """Whether to start the pool of everything left (k candidates). Under a conflict limit
    the answer must not depend on the clock (load-independent runs): only small pools.
    Otherwise: grounding and example merging alone take about a second per 2,500
    candidates, and a pool that could not even be searched is not started."""
    if conflicts is not None:
        return k <= conflict_pool
    return deadline - time.perf_counter() >= 3 * k / 2500


def search(prep: Prepared, time_limit: float = 10.0, strategy: str = "usc",
           conflicts: int | None = None, first_pool: int = 256, max_pool: int = 8192,
           conflict_pool: int = 1024, prove_lp: bool = False,
           lp_solver: str | None = None) -> Proof:
    """clingo on the `first_pool` best single rules (a third of the time), then on
    everything left (at most `max_pool` candidates: grounding grows with R E; at most
    `conflict_pool` under a conflict limit), until proven or out of time. Where that
    leaves a gap and `prove_lp`, the cut LP (with `lp_solver`) and its last step follow
    (`with_cut_lp`) until the time limit (under a conflict limit: until its rounds, clingo's
    conflict limit and the MIP's node limit end); the first pool then gets a tenth of the
    time, at most `LP_FIRST_POOL` seconds, and the pool of everything left runs only where
    it is at most `conflict_pool` candidates (the LP's reduced costs leave a smaller one)."""
    t0 = time.perf_counter()
    deadline = t0 + time_limit
    p, best, cost = prep.p, prep.best, prep.cost
    stages: dict = {}  # the seconds of the cut LP and its last steps, where they ran

    def finish(bound: int, pool: int, proof: str | None = "bounds") -> Proof:
        optimal = bool(bound >= cost)  # with the best hypothesis at that point
        return Proof(tuple(int(p.ids[r]) for r in best), int(cost), int(bound), optimal,
                     proof if optimal else None, prep.sizes, pool,
                     {**prep.seconds, "search": time.perf_counter() - t0, **stages})

    if not prep.left:
        return finish(cost, 0)
    lb = prep.lower
    k, pooled = first_pool, 0
    while True:
        pool = np.sort(prep.order[:k])
        good, bad = p.take(pool).unpacked()
        warm = tuple(int(i) for i in np.flatnonzero(np.isin(pool, best)))
        left = max(deadline - time.perf_counter(), 0.05)
        if len(pool) < min(prep.left, max_pool) and conflicts is None:
            # keep time for the pool of everything left, or nearly all of it for the cut LP
            left = max(min(left / 10, LP_FIRST_POOL) if prove_lp else left / 3, 0.05)
        sel = S.select(good, bad, p.positive, p.weight, p.length[pool], time_limit=left,
                       strategy=strategy, penalty=p.penalty, start=warm,
                       clingo_args=(f"--solve-limit={conflicts}",) if conflicts else ())
        found = tuple(sorted(int(pool[i]) for i in sel.chosen))
        if p.cost(found) < cost:
            best, cost = found, p.cost(found)
        # the candidates outside the pool that could still beat the best hypothesis
        rest = lb < cost
        rest[pool] = False
        if sel.optimal and not rest.any():
            return finish(cost, len(pool), "clingo")
        if sel.lower is not None:  # each pool's bound holds: keep the best of them
            outside = int(lb[rest].min()) if rest.any() else cost
            pooled = max(pooled, min(p.constant + sel.lower, outside))
        k = min(prep.left, max_pool)  # then straight to everything left (a global bound)
        if (len(pool) >= k or not _second_pool(k, deadline, conflicts, conflict_pool)
                or (prove_lp and k > conflict_pool)):  # the LP's fixing gives a smaller pool
            break
    if prove_lp:
        end = with_cut_lp(prep, best, cost, pooled, deadline, conflicts, conflict_pool,
                          solver=lp_solver)
        best, cost, pooled = end.best, end.cost, end.pooled
        stages.update(end.seconds)
        pool = pool if end.pool is None else end.pool
        if end.proof:
            return finish(cost, len(pool), end.proof)
    return finish(prep.bound(cost, pooled), len(pool))


@dataclasses.dataclass(frozen=True)
class Ended:
    """What `with_cut_lp` ends with: best/cost: the best hypothesis (rows of the problem)
    and its f; pooled: a lower bound over the whole space (the pool bound of
    `Prepared.bound`); proof: how `best` was proven optimal ("lp", "mip", "clingo") or None;
    pool: the candidates the last step was given, or None; seconds: per step run
    ("cut_lp", "clingo", "mip")."""

    best: tuple[int, ...]
    cost: int
    pooled: int
    proof: str | None
    pool: np.ndarray | None
    seconds: dict


def with_cut_lp(prep: Prepared, best: tuple[int, ...], cost: int, pooled: int,
                deadline: float, conflicts: int | None, conflict_pool: int,
                lp: cut_lp.CutLP | None = None, solver: str | None = None,
                stall_rounds: int = STALL_ROUNDS, node_limit: int = MIP_NODES) -> Ended:
    """The cut LP (`cut_lp.solve` with `solver`, or `lp` where given) on the candidates left:
    its bound holds for every H of them, its rounded solutions are hypotheses (the best
    replaces `best` where it is cheaper), and reduced-cost fixing keeps only the candidates
    whose own bound is below the best cost. None kept: `best` is optimal.
    Else clingo on the candidates kept and the LP's support, from `best`, where they are
    few (under a conflict limit: at most `conflict_pool`, searched to that limit with no
    clock; else where `_second_pool`'s estimate fits the time left, of which clingo gets a
    third where the MIP follows): where
    it exhausts them and every candidate kept at the cost it ends with is among them, that
    is optimal (its proofs are in integers). Else, with HiGHS's own module (the `prove`
    extra; the LP's rounds then stop once its bound has not risen for `stall_rounds` LPs),
    its branch and bound (`mip.solve`) on the candidates kept and the LP's rows, from
    `best`, in the time left (under a conflict limit: at most `node_limit` nodes): where it
    proves its optimum, that is the optimum over the whole space, since every H holding a
    candidate it leaves out costs at least `cost`.
    """
    p = prep.p
    t0 = time.perf_counter()
    branch = cut_lp.lp_solver(solver) is cut_lp.HighsLP
    if lp is None:
        lp = cut_lp.solve(p, deadline=None if conflicts is not None else deadline, known=cost,
                          solver=solver, stall_rounds=stall_rounds if branch else None)
    pooled = max(pooled, lp.bound)
    if lp.rounded_cost < cost:
        best, cost = tuple(sorted(lp.rounded)), lp.rounded_cost
    seconds = {"cut_lp": time.perf_counter() - t0}
    pool = None  # the last step's candidates

    def kept() -> np.ndarray:  # the candidates in some H cheaper than the best so far
        return np.flatnonzero(lp.members < cost)

    def ended(proof: str | None) -> Ended:
        return Ended(best, cost, pooled, proof, pool, seconds)

    if not kept().size:
        return ended("lp")
    few = np.union1d(np.union1d(kept(), lp.support), np.asarray(best, np.int64))
    left = deadline - time.perf_counter()
    if (len(few) <= conflict_pool if conflicts is not None
            else left >= 3 * len(few) / 2500):  # `_second_pool`'s estimate
        t1, pool = time.perf_counter(), few
        good, bad = p.take(pool).unpacked()
        sel = S.select(good, bad, p.positive, p.weight, p.length[pool],
                       time_limit=(None if conflicts is not None  # the limit is clingo's
                                   else max(left / 3 if branch else left, 0.05)),
                       strategy="usc", penalty=p.penalty,
                       start=tuple(int(i) for i in np.flatnonzero(np.isin(pool, best))),
                       clingo_args=(f"--solve-limit={conflicts}",) if conflicts else ())
        found = tuple(sorted(int(pool[i]) for i in sel.chosen))
        if p.cost(found) < cost:
            best, cost = found, p.cost(found)
        seconds["clingo"] = time.perf_counter() - t1
        if sel.optimal and not np.setdiff1d(kept(), pool).size:
            return ended("clingo")
    if not branch:
        return ended(None)
    t1 = time.perf_counter()
    pool = np.union1d(kept(), np.asarray(best, np.int64))
    found = mip.solve(p, lp.rows, pool, best,
                      deadline=None if conflicts is not None else deadline,
                      node_limit=node_limit if conflicts is not None else None)
    pooled = max(pooled, found.lower)  # the pool holds `best`: no more than `cost`
    if found.cost < cost:
        best, cost = found.chosen, found.cost
    seconds["mip"] = time.perf_counter() - t1
    return ended("mip" if found.proven else None)


def solve(p: R.Problem, time_limit: float = 10.0, strategy: str = "usc",
          conflicts: int | None = None, first_pool: int = 256, anchors: int = 64) -> Proof:
    """The optimum over all candidates of `p` (see the module docstring)."""
    t0 = time.perf_counter()
    prep = prepare(p, anchors=anchors)
    left = time_limit - (time.perf_counter() - t0)
    return search(prep, left, strategy, conflicts, first_pool)
