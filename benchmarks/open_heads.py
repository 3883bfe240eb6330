"""Long exact runs on one head's candidates left by `exact.prepare`: how far clingo or a MILP
gets where the learner's budget ends with a gap (docs/results.md 3).

    python benchmarks/open_heads.py TRACES --head east [--solver clingo|milp|lp] [--seconds 300]
        [--then-seconds S [--then kept|support]] [--bias FILE] [--json OUT]

`clingo`: `select.select` (core-guided, `usc`) on every candidate left, warm-started from the
learner's known hypothesis. `milp`: HiGHS through `scipy.optimize.milp` (scipy comes with
jax) on the same problem, x_r binary per candidate, z_e in [0, 1] per example (1: lost), one
row per positive (z_e + the x_r deriving it >= 1) and one per violation pair (z_e >= x_r).
`lp`: a bound only: the same MILP's LP relaxation, strengthened by cuts (`solve_cut_lp`), with
HiGHS's own Python module (`pip install highspy`: it keeps the basis between rounds); with
`--then-seconds S`, clingo then runs for S seconds on the LP's support and every candidate
the LP's reduced costs do not exclude (which proves the optimum where it exhausts them), or
with `--then support` on the support alone (better hypotheses, no proof).
Either way the whole-space bound is `exact.Prepared.bound` with the solver's as the pool
bound (the pool holds every candidate left), as `exact.search` reports it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def solve_milp(q, seconds: float) -> tuple[tuple[int, ...] | None, float, str]:
    """(rows chosen or None, dual bound + constant or -inf, status) of the MILP of problem `q`."""
    from scipy import sparse
    from scipy.optimize import Bounds, LinearConstraint
    from scipy.optimize import milp as highs

    good, bad = q.unpacked()
    r, e = good.shape
    positives = np.flatnonzero(q.positive)
    pos_row, rule = np.nonzero(good[:, positives].T)
    cover = sparse.hstack([
        sparse.csr_matrix((np.ones(len(rule)), (pos_row, rule)), shape=(len(positives), r)),
        sparse.csr_matrix((np.ones(len(positives)), (np.arange(len(positives)), positives)),
                          shape=(len(positives), e))])
    viol_rule, viol_example = np.nonzero(bad)
    m = len(viol_rule)
    pairs = sparse.csr_matrix(
        (np.concatenate([-np.ones(m), np.ones(m)]),
         (np.tile(np.arange(m), 2), np.concatenate([viol_rule, r + viol_example]))),
        shape=(m, r + e))
    at_least = np.concatenate([np.ones(len(positives)), np.zeros(m)])
    cost = np.concatenate([q.length, q.penalty * q.weight]).astype(np.float64)
    print(f"  MILP: {cover.shape[0] + m:,} rows, {cover.nnz + pairs.nnz:,} nonzeros", flush=True)
    res = highs(cost, constraints=LinearConstraint(sparse.vstack([cover, pairs]), at_least),
                integrality=np.concatenate([np.ones(r), np.zeros(e)]), bounds=Bounds(0, 1),
                options={"time_limit": seconds, "mip_rel_gap": 0.0})
    chosen = None if res.x is None else tuple(int(i) for i in np.flatnonzero(res.x[:r] > 0.5))
    dual = getattr(res, "mip_dual_bound", None)  # None or nan where the root did not finish
    lower = -np.inf if dual is None or np.isnan(dual) else q.constant + dual
    return chosen, lower, res.message


def solve_cut_lp(q, seconds: float, per_positive: int = 3
                 ) -> tuple[int, int, str, np.ndarray, np.ndarray]:
    """(a proven lower bound on the optimum of problem `q`, rounds, HiGHS's last status, the
    last round's x, and per candidate a proven lower bound on every H that holds it): the
    LP relaxation of the MILP above, in rounds. Each round adds the pair rows z_n >= x_r the
    solution violates and, for each positive e, the `per_positive` most violated cover cuts

        z_e + z_n + sum of x_r over the rules r deriving e that do not violate n  >= 1,

    valid for every H: H loses e, or covers it with a rule that keeps n, or else each rule of
    H deriving e violates n. Near-duplicate rules share a positive's cover fractionally and
    pay each counterexample they all violate a fraction; the cuts charge that counterexample
    in full. The bound is the Lagrangian of each round's duals y >= 0,
    b.y + sum_j min(0, c_j - (A^T y)_j), in integers (y scaled by 2^24, floored), so it holds
    whatever the solver's tolerance; the best round's is kept, and with it each candidate's
    bound b.y + sum_j min(0, d_j) + max(0, d_r) (d: the reduced costs; an H that holds r
    pays d_r in full): reduced-cost fixing, the candidates whose bound reaches a known
    hypothesis's cost are in no cheaper H. It stops when nothing is violated (the LP optimum
    over every pair row and cover cut), when HiGHS ends a solve without an optimum, or at
    `seconds`."""
    import highspy
    from scipy import sparse

    good, bad = q.unpacked()
    r, e = good.shape
    positives = np.flatnonzero(q.positive)
    cost = np.concatenate([q.length, q.penalty * q.weight]).astype(np.int64)
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.addCols(r + e, cost.astype(np.float64), np.zeros(r + e), np.ones(r + e), 0,
              np.zeros(r + e, np.int32), np.zeros(0, np.int32), np.zeros(0))
    rows, coefs, rhs = [], [], []  # A v >= b, in HiGHS's row order

    def add(index_lists, coef_lists, lower):
        starts = np.cumsum([0] + [len(i) for i in index_lists[:-1]]).astype(np.int32)
        index, coef = np.concatenate(index_lists), np.concatenate(coef_lists)
        h.addRows(len(index_lists), lower, np.full(len(lower), highspy.kHighsInf), len(index),
                  starts, index.astype(np.int32), coef.astype(np.float64))
        rows.extend(index_lists), coefs.extend(coef_lists), rhs.extend(lower)

    def cover(lists):  # sum of the variables >= 1
        add(lists, [np.ones(len(i)) for i in lists], np.ones(len(lists)))

    cover([np.append(np.flatnonzero(good[:, i]), r + i) for i in positives])
    scale, best, deadline = 1 << 24, -(1 << 62), time.perf_counter() + seconds
    h.setOptionValue("time_limit", seconds)  # HiGHS counts it over all runs of `h`
    for round_ in range(1, 10_000):
        h.run()
        status = h.modelStatusToString(h.getModelStatus())
        solution = h.getSolution()
        # one dual per row: rows are added only between solves
        y = np.floor(np.maximum(np.asarray(solution.row_dual), 0) * scale).astype(np.int64)
        a = sparse.csr_matrix((np.concatenate(coefs).astype(np.int64),
                               (np.repeat(np.arange(len(rows)), [len(i) for i in rows]),
                                np.concatenate(rows))), shape=(len(rows), r + e))
        reduced = cost * scale - a.T @ y
        lagrangian = int(np.asarray(rhs, np.int64) @ y) + int(np.minimum(reduced, 0).sum())
        if -(-lagrangian // scale) > best:  # the optimum is an integer
            best = -(-lagrangian // scale)
            members = -(-(lagrangian + np.maximum(reduced[:r], 0)) // scale) + q.constant
        v = np.asarray(solution.col_value)
        x, z = v[:r], v[r:]
        used = np.flatnonzero(x > 1e-9)
        rule, example = np.nonzero(bad[used] & (z < x[used, None] - 1e-7))
        pairs = [np.array([r + j, used[i]]) for i, j in zip(rule, example)]
        derive = good[used][:, positives].T * x[used]  # [Q, used]
        short = (1 - z[positives] - derive.sum(1))[:, None] + derive @ bad[used] - z
        short[np.arange(len(positives)), positives] = -1
        top = np.argsort(-short, axis=1)[:, :per_positive]
        cuts = [np.concatenate([np.flatnonzero(good[:, i] & ~bad[:, j]), [r + i, r + j]])
                for k, i in enumerate(positives) for j in top[k] if short[k, j] > 1e-6]
        print(f"  round {round_} ({status}): LP {h.getInfo().objective_function_value + q.constant:.2f}, "
              f"bound {best + q.constant}, {len(pairs)} pair rows and {len(cuts)} cuts added",
              flush=True)
        if (not pairs and not cuts) or status != "Optimal" or time.perf_counter() >= deadline:
            return best + q.constant, round_, status, x, members
        if pairs:
            add(pairs, [np.array([1.0, -1.0])] * len(pairs), np.zeros(len(pairs)))
        if cuts:
            cover(cuts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("traces")
    ap.add_argument("--head", required=True)
    ap.add_argument("--solver", choices=("clingo", "milp", "lp"), default="clingo")
    ap.add_argument("--seconds", type=float, default=300.0)
    ap.add_argument("--then-seconds", type=float, default=0.0, metavar="SECONDS",
                    help="lp: then clingo for SECONDS on the candidates the reduced-cost "
                         "fixing keeps (a proof if it exhausts them) and the LP's support")
    ap.add_argument("--then", choices=("kept", "support"), default="kept",
                    help="the pool of --then-seconds: the kept candidates and the LP's "
                         "support, or the support alone (a search for better hypotheses)")
    ap.add_argument("--bias")
    ap.add_argument("--json")
    args = ap.parse_args()
    from pomcp_jax.learn import build_examples, load_bias
    from pomcp_jax.learn import select as S
    from pomcp_jax.learn.learner import prepare_head
    from pomcp_jax.traces import domain_of, load_traces

    traces = load_traces(args.traces)
    sig = domain_of(traces).signature
    bias = load_bias(args.bias or os.path.join("rules", f"{traces.domain}.bias"), sig)
    with_var = dict(bias.heads).get(args.head)
    if with_var is None:
        ap.error(f"no head {args.head!r} in the bias (heads: {[h for h, _ in bias.heads]})")
    t0 = time.perf_counter()
    prep = prepare_head(build_examples(traces, sig), bias, sig, args.head, with_var).prep
    q = prep.p
    if not prep.left:
        ap.exit(message=f"{args.head}: no candidate left: the reductions prove cost "
                        f"{prep.cost} optimal\n")
    print(f"{args.head}: {prep.left:,} candidates left, known hypothesis {prep.cost}, "
          f"prepared in {time.perf_counter() - t0:.1f} s", flush=True)
    t1 = time.perf_counter()
    if args.solver == "clingo":
        good, bad = q.unpacked()
        sel = S.select(good, bad, q.positive, q.weight, q.length, time_limit=args.seconds,
                       strategy="usc", penalty=q.penalty, start=prep.best)
        chosen, status = tuple(sel.chosen), "optimal" if sel.optimal else "time limit"
        lower = float("-inf") if sel.lower is None else q.constant + sel.lower
    elif args.solver == "milp":
        chosen, lower, status = solve_milp(q, args.seconds)
    else:
        lower, rounds, last, x, members = solve_cut_lp(q, args.seconds)
        chosen, status = None, f"{rounds} rounds, last {last}"
        kept = int((members < prep.cost).sum())
        print(f"  reduced-cost fixing keeps {kept:,} of {prep.left:,} candidates (cost "
              f"{prep.cost})", flush=True)
        if args.then_seconds:  # the LP's support and every candidate the fixing keeps
            pool = np.flatnonzero((x > 1e-9) | (members < prep.cost))
            if args.then == "support":
                pool = np.flatnonzero(x > 1e-9)
            pool = np.union1d(pool, prep.best)
            good, bad = q.take(pool).unpacked()
            sel = S.select(good, bad, q.positive, q.weight, q.length[pool],
                           time_limit=args.then_seconds, strategy="usc", penalty=q.penalty,
                           start=tuple(np.flatnonzero(np.isin(pool, prep.best))))
            chosen = tuple(int(pool[i]) for i in sel.chosen)
            # proven where clingo exhausted a pool holding every candidate the fixing keeps
            # at the cost found
            outside = np.setdiff1d(np.flatnonzero(members < q.cost(chosen)), pool)
            status += (f"; clingo on {len(pool):,} ({args.then}): "
                       f"{'optimal' if sel.optimal else 'time limit'} at {q.cost(chosen)}, "
                       f"{outside.size:,} kept candidates outside")
            if sel.optimal and not outside.size:
                lower = q.cost(chosen)
    found = None if chosen is None else q.cost(chosen)
    best = prep.cost if found is None else min(prep.cost, found)
    bound = prep.bound(best, lower)
    out = {"head": args.head, "solver": args.solver, "seconds": time.perf_counter() - t1,
           "left": prep.left, "known": prep.cost, "found": found, "status": status,
           "solver_bound": lower, "bound": bound, "best": best}
    print(f"  {args.solver} {out['seconds']:.1f} s ({status}): found {found}, its bound "
          f"{lower:g}; over the whole space: best {best}, bound {out['bound']:g}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
