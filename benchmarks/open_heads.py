"""Long exact runs on one head's candidates left by `exact.prepare`: how far clingo or a MILP
gets where the learner's budget ends with a gap (docs/results.md 3).

    python benchmarks/open_heads.py TRACES --head east [--solver clingo|milp|lp] [--seconds 300]
        [--then-seconds S] [--lp highspy|scipy] [--max-pairs N] [--bias FILE] [--json OUT]

`clingo`: `select.select` (core-guided, `usc`) on every candidate left, warm-started from the
learner's known hypothesis. `milp`: HiGHS through `scipy.optimize.milp` (scipy comes with
jax) on the same problem, x_r binary per candidate, z_e in [0, 1] per example (1: lost), one
row per positive (z_e + the x_r deriving it >= 1) and one per violation pair (z_e >= x_r).
`lp`: the learner's cut LP (`pomcp_jax.learn.cut_lp`: the same MILP's LP relaxation
strengthened by cover cuts, its rounded solutions, reduced-cost fixing), for as many rounds
as it takes within `--seconds`, one line per round (`--max-pairs`: pair rows a round adds
at most, 0 for all); with `--then-seconds S`, the learner's
last step (`exact.with_cut_lp`) then runs for S seconds on the candidates the LP's reduced
costs do not exclude: HiGHS's branch and bound on the LP's rows where highspy is the LP
solver (`pomcp_jax.learn.mip`), else clingo on those and the LP's support; either proves
the optimum where it ends.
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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("traces")
    ap.add_argument("--head", required=True)
    ap.add_argument("--solver", choices=("clingo", "milp", "lp"), default="clingo")
    ap.add_argument("--seconds", type=float, default=300.0)
    ap.add_argument("--then-seconds", type=float, default=0.0, metavar="SECONDS",
                    help="lp: then the learner's last step for SECONDS on the candidates "
                         "the reduced-cost fixing keeps (the MIP with highspy, else clingo)")
    ap.add_argument("--lp", choices=("highspy", "scipy"),
                    help="lp: the LP solver (default: highspy where installed)")
    ap.add_argument("--max-pairs", type=int, metavar="N",
                    help="lp: pair rows a round adds at most (0: all; default: the "
                         "learner's, cut_lp.MAX_PAIRS)")
    ap.add_argument("--bias")
    ap.add_argument("--json")
    args = ap.parse_args()
    from pomcp_jax.learn import build_examples, cut_lp, load_bias
    from pomcp_jax.learn import exact as X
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
        max_pairs = (cut_lp.MAX_PAIRS if args.max_pairs is None
                     else args.max_pairs or None)
        lp = cut_lp.solve(q, max_rounds=10_000, max_pairs=max_pairs,
                          deadline=t1 + args.seconds, solver=args.lp, known=prep.cost,
                          log=lambda *row: print(
                              "  round {} LP {:.2f}, bound {}, {} pair rows and {} cuts "
                              "added, {} candidates free".format(*row), flush=True))
        lower, chosen = lp.bound, lp.rounded  # its best rounded solution
        status = (f"{lp.rounds} rounds with {cut_lp.lp_solver(args.lp).name}, "
                  f"{'complete' if lp.complete else 'stopped'}")
        known = min(prep.cost, lp.rounded_cost)
        print(f"  reduced-cost fixing keeps {int((lp.members < known).sum()):,} of "
              f"{prep.left:,} candidates (cost {known})", flush=True)
        if args.then_seconds:  # the learner's last step (`exact.with_cut_lp`) on this LP
            end = X.with_cut_lp(prep, prep.best, prep.cost, 0,
                                time.perf_counter() + args.then_seconds, None, 0, lp,
                                solver=args.lp)
            chosen, cost = end.best, end.cost
            steps = " then ".join(f"{k} {v:.1f} s" for k, v in end.seconds.items())
            status += (f"; {steps}, last on {0 if end.pool is None else len(end.pool):,} "
                       f"candidates: {'proven (' + end.proof + ')' if end.proof else 'not proven'}"
                       f" at {cost}")
            lower = cost if end.proof else max(lower, end.pooled)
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
