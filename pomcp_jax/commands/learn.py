"""`pomcp-jax learn`: learn ASP rules from a trace file (examples as in the paper, 5.2).

The domain options may be left out when the trace file records them. Progress is printed per
head task; `--json` writes the report (non-covered examples, stage times, |S_M|, optimal
proven per head, rule distance to `--reference`).

The robustness study (the paper's Fig. 4a/b) is this command on a fraction of the examples,
compared with the rules learned from all of them:

    pomcp-jax learn --traces T.npz --out full.lp
    pomcp-jax learn --traces T.npz --fraction F --seed K --reference full.lp \
        --out F_K.lp --json F_K.json    # F = 0.1 .. 1.0, K = 0, 1, 2

and each JSON's `uncovered_fraction` (Fig. 4a) and `distance_normalized` (Fig. 4b; per head
in `distance`) are the points; `pomcp-jax sweep experiments/robustness.toml` runs exactly
these invocations (`pomcp_jax.sweep.learn_cell`) and plots them.
"""

from __future__ import annotations

import argparse
import os
import time

from pomcp_jax.commands._common import add_rules_arguments, check_output

HELP = ("learn ASP rules (an .lp file) from POMCP traces: ILASP's cost over the whole mode "
        "bias, each head proven optimal or reported with its bound and gap")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from pomcp_jax.commands._common import add_domain_arguments

    add_domain_arguments(parser, required=False)
    parser.add_argument("--traces", required=True, help="trace file from `pomcp-jax trace`")
    parser.add_argument("--bias", help="mode bias file (default rules/<domain>.bias)")
    parser.add_argument("--max-body", type=int, help="conditions per rule (bias default)")
    parser.add_argument("--time-limit", type=float, default=10.0,
                        help="selection seconds per head at most (10)")
    parser.add_argument("--select", default="above-mean",
                        choices=("above-mean", "below-mean", "all"))
    parser.add_argument("--quantile", type=float, help="keep episodes >= this return quantile")
    parser.add_argument("--fraction", type=float, default=1.0, help="share of steps kept")
    parser.add_argument("--seed", type=int, default=0, help="seed of --fraction")
    parser.add_argument("--penalty", type=int, default=1,
                        help="ILASP objective: penalty*uncovered + length (1); 0 = "
                             "lexicographic (coverage first, then length)")
    parser.add_argument("--strategy", default="usc", choices=("bb", "usc"),
                        help="clingo --opt-strategy for the candidate pools (usc: "
                             "core-guided, it also proves a lower bound when stopped)")
    parser.add_argument("--time-budget", type=float,
                        help="search seconds for all heads together, shared out as heads start "
                             "(default 3, so that the whole command takes under 10 s; none "
                             "with --conflict-limit, whose results must not depend on load)")
    parser.add_argument("--conflict-limit", type=int,
                        help="clingo conflicts per candidate pool: a load-independent limit "
                             "(reproducible results; combine with a generous --time-limit)")
    parser.add_argument("--workers", type=int, default=2,
                        help="head tasks learned side by side, in threads (2)")
    parser.add_argument("--reference", help="rule file to report the rule distance to")
    add_rules_arguments(parser, verify=False)  # --const for the --reference file
    parser.add_argument("--out", required=True, help="the .lp file to write")
    parser.add_argument("--json", help="also write the report as JSON")
    parser.add_argument("--export-ilasp", metavar="DIR",
                        help="also write each head's examples as an ILASP task DIR/HEAD.las")


def main(args: argparse.Namespace) -> int:
    from pomcp_jax.asp import compile_rules, parse_file
    from pomcp_jax.commands._common import consts_from_args, domain_of_traces, write_json
    from pomcp_jax.learn.distance import distance
    from pomcp_jax.learn.examples import build_examples
    from pomcp_jax.learn.learner import learn
    from pomcp_jax.learn.space import load_bias
    from pomcp_jax.traces import load_traces

    check_output(args.out, "--out")
    t0 = time.perf_counter()
    traces = load_traces(args.traces)
    domain = domain_of_traces(traces, args.traces, args.domain)
    sig = domain.signature
    examples = build_examples(traces, sig, args.select, args.quantile, args.fraction, args.seed)
    t1 = time.perf_counter()
    bias_path = args.bias or os.path.join("rules", f"{traces.domain}.bias")
    bias = load_bias(bias_path, sig, args.max_body)
    print(f"{args.traces}: {traces.num_episodes} episodes, kept "
          f"{examples.info['episodes_kept']} ({examples.info['selection']}), "
          f"{examples.raw_examples} examples, {examples.merged_examples} after merging")

    def progress(h) -> None:
        state = "optimal" if h.optimal else f"bound {h.bound} gap {h.gap}"
        print(f"  {h.head:<9} |S_M| {h.space:>7}  distinct {h.distinct:>6}  left "
              f"{h.sizes.get('left', 0):>6}  rules {len(h.rules)}  not covered "
              f"{h.uncovered}/{h.total}  cost {h.cost} {state}  "
              f"{h.seconds['space'] + h.seconds['coverage'] + h.seconds['selection']:.2f} s",
              flush=True)

    if args.export_ilasp:
        from pomcp_jax.learn.ilasp import export_tasks

        paths = export_tasks(examples, bias, sig, args.export_ilasp)
        print(f"wrote {len(paths)} ILASP tasks to {args.export_ilasp}")
    result = learn(examples, bias, sig, args.time_limit, args.strategy,
                   args.penalty or None, progress, example_seconds=t1 - t0,
                   workers=args.workers,
                   budget=args.time_budget if args.time_budget is not None else (
                       None if args.conflict_limit else 3.0),
                   conflicts=args.conflict_limit)
    text = result.program()
    compile_rules(text, sig)  # the output must be a rule file the planner accepts
    directory = os.path.dirname(args.out)
    if directory:
        os.makedirs(directory, exist_ok=True)
    with open(args.out, "w") as f:
        f.write(text)
    report = result.report()
    report["bias"] = bias_path
    report["traces"] = args.traces
    if args.reference:  # parsed here: its errors and constants are the reference's own
        report["distance"] = distance(text, parse_file(args.reference,
                                                        consts_from_args(args)))
        total = sum(d["distance"] for d in report["distance"].values())
        size = sum(d["reference_size"] for d in report["distance"].values())
        report["distance_total"] = total
        report["distance_normalized"] = total / size if size else 0.0
        print(f"rule distance to {args.reference}: {total} (normalized "
              f"{report['distance_normalized']:.3f}); per head "
              + ", ".join(f"{h} {d['distance']}" for h, d in report["distance"].items()))
    s = result.seconds
    print(f"non-covered: {100 * result.uncovered_fraction:.1f} %; stages: " + ", ".join(
        f"{k} {v:.2f} s" for k, v in s.items()) + f"; wrote {args.out}")
    if args.json:
        write_json(args.json, report)
    return 0
