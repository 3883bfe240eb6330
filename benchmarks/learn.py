"""Benchmark of the rule learner on real trace files: the time of each stage, |S_M|, the
candidates left after each exact reduction, examples before/after merging, and per head
the cost, the proven lower bound and whether the optimum was proven over the whole space.

    python benchmarks/learn.py TRACES [--bias FILE] [--time-limit S] [--repeat 2]
        [--workers 2] [--budget S] [--reference rules/rocksample_paper.lp] [--json OUT]

Each repeat runs the whole pipeline twice: once with one worker (stage times are then
exact, wall and CPU) and once with `--workers` threads (the total wall time, what the
issue's "<= 10 s on 2 cores" target is about). On a shared machine wall time is noisy and
CPU time is the steadier number: both are printed, for every repeat.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def run(traces_path: str, bias_path: str | None, time_limit: float, workers: int,
        reference: str | None, budget: float | None = None) -> dict:
    from pomcp_jax.learn import build_examples, distance, learn, load_bias
    from pomcp_jax.traces import domain_of, load_traces

    t0, c0 = time.perf_counter(), time.process_time()
    traces = load_traces(traces_path)
    sig = domain_of(traces).signature
    examples = build_examples(traces, sig)
    t1, c1 = time.perf_counter(), time.process_time()
    bias = load_bias(bias_path or os.path.join("rules", f"{traces.domain}.bias"), sig)
    result = learn(examples, bias, sig, time_limit=time_limit, workers=workers,
                   budget=budget)
    t2, c2 = time.perf_counter(), time.process_time()
    out = {"traces": traces_path, "workers": workers, "time_limit": time_limit,
           "budget": budget,
           "examples_raw": result.examples_raw, "examples_merged": result.examples_merged,
           "uncovered_pct": 100 * result.uncovered_fraction,
           "examples_s": t1 - t0, "examples_cpu": c1 - c0, "total_s": t2 - t0,
           "total_cpu": c2 - c0, "stages": result.seconds,
           "heads": {h.head: {"space": h.space, "sizes": h.sizes, "pool": h.pool,
                              "cost": h.cost, "bound": h.bound, "optimal": h.optimal,
                              "uncovered": h.uncovered, "total": h.total,
                              "seconds": h.seconds} for h in result.heads}}
    if reference:
        d = distance(result.program(), reference)
        out["distance"] = sum(v["distance"] for v in d.values())
        out["distance_per_head"] = {k: v["distance"] for k, v in d.items()}
    return out


def show(r: dict) -> None:
    s = r["stages"]
    proven = sum(h["optimal"] for h in r["heads"].values())
    print(f"workers {r['workers']} budget {r['budget']}: examples {r['examples_raw']} -> "
          f"{r['examples_merged']} merged; non-covered {r['uncovered_pct']:.1f} %; optimal proven "
          f"{proven}/{len(r['heads'])} heads"
          + (f"; distance {r['distance']}" if "distance" in r else ""))
    print(f"  total {r['total_s']:.2f} s wall / {r['total_cpu']:.2f} s CPU; examples "
          f"{r['examples_s']:.2f}/{r['examples_cpu']:.2f}; heads wall {s['heads_wall']:.2f}")
    if r["workers"] == 1:
        print("  stages (wall / CPU s): " + ", ".join(
            f"{k} {s[k]:.2f}/{s.get(k + '_cpu', float('nan')):.2f}"
            for k in ("space", "coverage", "reduction", "search")))
        for h, v in r["heads"].items():
            state = "optimal" if v["optimal"] else f"bound {v['bound']}"
            print(f"    {h:<9} |S_M| {v['space']:>6} "
                  + " -> ".join(str(n) for n in v["sizes"].values())
                  + f" pool {v['pool']:>5} cost {v['cost']} {state:<10} uncovered "
                  f"{v['uncovered']}/{v['total']}  reduce+search "
                  f"{v['seconds']['reduction'] + v['seconds']['search']:.2f} s")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("traces")
    ap.add_argument("--bias")
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--budget", type=float, default=3.0,
                    help="learn(budget=...) for the multi-worker runs (3, the CLI default)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--reference")
    ap.add_argument("--json")
    args = ap.parse_args()
    runs = []
    for _ in range(args.repeat):
        for workers in sorted({1, args.workers}):
            budget = args.budget if workers > 1 else None
            runs.append(run(args.traces, args.bias, args.time_limit, workers, args.reference,
                            budget))
            show(runs[-1])
    if args.json:
        with open(args.json, "w") as f:
            json.dump(runs, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
