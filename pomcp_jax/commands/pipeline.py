"""`pomcp-jax pipeline --domain rocksample`: the paper's method end to end, on a small default.

Stages, each timed and each leaving its artefact in --out (a rerun reuses what is there):

1. traces   the training planner's traces (legal knowledge), as `trace`  -> traces in work/
2. learn    rules learned from the episodes with return >= the mean       -> learned.lp
3. verify   compiled mask == clingo on random contexts, as `verify`        -> verify.txt
4. evaluate a paired sweep on fresh instances: legal vs learned rules (and the paper's)
                                                                             -> results.csv
5. report   the table (n, mean ± std, 95 % CI, paired difference) and the figure
                                                                             -> report.md, plot.png

The evaluation is an ordinary sweep (`pomcp_jax.sweep`), so it is resumable like any other,
and the learned rule set is the one the sweep itself would learn from the same recipe.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time

HELP = "traces -> learn -> verify -> paired evaluation with and without the rules -> report"

# The embedded defaults: small enough for a few minutes on 2 cores, shaped like the paper's
# study (train on RockSample(12,4) / Battery L=35, evaluate on fresh paired instances).
DOMAINS = {
    "rocksample": {"domain": {"name": "rocksample", "size": 12, "rocks": 4,
                              "half_efficiency": 5},
                   "paper": "rules/rocksample_paper.lp"},
    "battery": {"domain": {"name": "battery", "length": 35},
                "paper": "rules/battery_paper.lp"},
}
VERIFY_CONTEXTS = 500  # random contexts of the verify stage

PRESETS = {  # traces: sims, episodes; evaluation: sims, episodes
    "default": {"traces": {"sims": 2048, "episodes": 40}, "sims": [1024, 4096],
                "episodes": 10},
    "quick": {"traces": {"sims": 512, "episodes": 12}, "sims": [512], "episodes": 4},
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--domain", default="rocksample", choices=sorted(DOMAINS))
    parser.add_argument("--quick", action="store_true",
                        help="an even smaller preset (about a minute or two)")
    parser.add_argument("--out", help="output folder (default pipeline/DOMAIN[_quick])")
    parser.add_argument("--workers", type=int, help="processes (default: one per core)")
    parser.add_argument("--no-paper", action="store_true",
                        help="leave the paper's hand-written rules out of the evaluation")
    parser.add_argument("--const", action="append", default=[], metavar="NAME=VALUE",
                        help="a constant of the paper's rule file, as clingo's -c "
                             "(repeatable)")
    parser.add_argument("--no-progress", action="store_true",
                        help="no progress bar over the evaluated cells")
    parser.add_argument("--no-verify", action="store_true",
                        help="evaluate without first checking each rule file against clingo "
                             "(the verify stage still runs)")


def config(domain: str, quick: bool, paper: bool = True, consts: dict | None = None) -> dict:
    """The sweep config (as parsed TOML) of the evaluation stage; `consts` are the paper
    file's `-c` constants."""
    spec, preset = DOMAINS[domain], PRESETS["quick" if quick else "default"]
    rules = {"learned": {"traces": {**preset["traces"], "seed": 1000},
                         "learn": {"select": "above_mean"}}}
    knowledge = ["legal", "rules:learned"]
    if paper:
        rules["paper"] = {"file": spec["paper"], "const": consts} if consts else spec["paper"]
        knowledge.append("rules:paper")
    return {"sweep": {"name": f"pipeline_{domain}", "figure": f"pipeline: {domain}, "
                      "POMCP with and without the learned rules"},
            "domain": spec["domain"], "run": {"episodes": preset["episodes"]},
            "rules": rules, "grid": {"seed": [0], "sims": preset["sims"],
                                     "knowledge": knowledge},
            "plot": {"x": "sims"}}


def to_toml(table: dict, prefix: str = "") -> str:
    """TOML text of a config dict (strings, numbers, booleans, lists, nested tables), which
    `pomcp-jax sweep` reads back as the same dict."""
    def value(v) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(f"no TOML form for {v!r}")

    lines = [f"{k} = {value(v)}" for k, v in table.items() if not isinstance(v, dict)]
    for k, v in table.items():
        if isinstance(v, dict):
            name = f"{prefix}.{k}" if prefix else k
            lines += ["", f"[{name}]", to_toml(v, name).strip("\n")]
    return "\n".join(lines).strip("\n") + "\n"


class Stages:
    """Runs named stages in order, timing each and printing one line per stage."""

    def __init__(self):
        self.times: list[tuple[str, float, str]] = []

    def run(self, name: str, fn, *args):
        print(f"[{name}] ...", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        result = fn(*args)
        seconds = time.perf_counter() - t0
        lines = result.strip().splitlines() if isinstance(result, str) else []
        note = lines[-1] if lines else ""  # a path, or verify's "disagreements: 0"
        self.times.append((name, seconds, note))
        print(f"[{name}] {seconds:.1f} s {note}", file=sys.stderr, flush=True)
        return result


def main(args: argparse.Namespace) -> int:
    import domains
    from pomcp_jax import plot
    from pomcp_jax import sweep as sweeps
    from pomcp_jax.asp.verify import verify_file
    from pomcp_jax.commands._common import check_output, consts_from_args
    from pomcp_jax.evaluate import default_workers

    workers = args.workers or default_workers()
    out = args.out or os.path.join("pipeline", args.domain + ("_quick" if args.quick else ""))
    check_output(out, "--out", directory=True)
    os.makedirs(out, exist_ok=True)
    raw = config(args.domain, args.quick, not args.no_paper, consts_from_args(args))
    source = os.path.join(out, "pipeline.toml")  # written, so that the meta names a real file
    with open(source, "w") as f:
        f.write(to_toml(raw))
    sweep = sweeps.from_dict(raw, source=source)
    results = os.path.join(out, "results.csv")
    context = sweeps.Context(sweep=sweep, workers=workers, workdir=sweeps.workdir_of(results))
    learned = sweep.rules["learned"]
    options = {k: v for k, v in sweep.fixed.items()
               if k in domains.option_names(sweep.domain) and v is not None}
    stages = Stages()
    t0 = time.perf_counter()

    recipe = sweeps.trace_recipe(sweep.domain, options, learned.recipe["traces"])
    traces = stages.run("traces", sweeps.trace_file, recipe, context.workdir, workers)
    rules = stages.run("learn", sweeps.rules_path, learned, sweep, context.workdir, workers)
    shutil.copyfile(rules, os.path.join(out, "learned.lp"))
    domain = sweeps.domain_of(sweep, options)

    def verify() -> str:
        check = verify_file(rules, domain, random=VERIFY_CONTEXTS)
        text = check.text(domain.action_names)
        with open(os.path.join(out, "verify.txt"), "w") as f:
            f.write(text + "\n")
        if not check.ok:
            raise ValueError(f"{rules}: the compiled mask disagrees with clingo on "
                             f"{check.report.disagreements} of {check.report.checked} "
                             f"contexts (see {out}/verify.txt)")
        return text

    report = stages.run("verify", verify)
    stages.run("evaluate", lambda: _evaluate(sweeps, sweep, results, workers,
                                             not args.no_verify, not args.no_progress))
    rows, _ = plot.load(results)
    table = plot.table(rows, "sims", "legal")
    figure = stages.run("plot", plot.draw, results, os.path.join(out, "plot.png"))
    total = time.perf_counter() - t0
    timings = _timings(rows, stages, total)
    text = _report(args.domain, sweep, traces, rules, report, table, timings, figure)
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(text)
    print(f"{table}\n\n{timings}\n\n{out}/report.md, {figure}")
    return 0


def _evaluate(sweeps, sweep, results: str, workers: int, verify: bool = True,
              progress: bool = True) -> str:
    report = sweeps.run(sweep, results, workers=workers, progress=progress,
                        log=lambda text: print(text, file=sys.stderr), verify=verify)
    return f"({report.ran} cells run, {report.skipped} reused)"


def _timings(rows: list[dict], stages: Stages, total: float) -> str:
    """Markdown: compile and run seconds per evaluated cell, then the stages' wall times."""
    lines = ["| sims | knowledge | compile s | run s | simulations/s |", "|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["knowledge"], int(r["sims"]))):
        compile_s, run_s, rate = (float(r.get(k) or "nan")
                                  for k in ("compile_s", "run_s", "sims_per_s"))
        lines.append(f"| {r['sims']} | {r['knowledge']} | {compile_s:.1f} | {run_s:.1f} | "
                     f"{rate:,.0f} |")
    stage_times = ", ".join(f"{name} {seconds:.1f} s" for name, seconds, _ in stages.times)
    return "\n".join(lines) + f"\n\nWall time: {stage_times}; total {total:.1f} s."


def _report(domain, sweep, traces, rules, verify, table, timings, figure) -> str:
    with open(rules) as f:
        learned = f.read().strip()
    recipe = sweep.rules["learned"].recipe
    return f"""# pipeline: {domain}

Training traces: {recipe['traces']['episodes']} episodes at {recipe['traces']['sims']}
simulations ({traces}); examples from episodes with return >= the mean. Evaluation: fresh
instances (seed 0), {sweep.fixed['episodes']} episodes per point, the same instances for every
knowledge setting (paired).

## Returns

{table}

![figure]({os.path.basename(figure)})

## Learned rules

```
{learned}
```

## Verification (compiled mask vs clingo)

```
{verify.strip()}
```

## Timings

{timings}
"""
