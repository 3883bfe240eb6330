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
the same learning (`pomcp_jax.learn.rule_file`, from `pomcp_jax.sweep.learn_cell`) and plots
them.
"""

from __future__ import annotations

import argparse

from pomcp_jax.commands._common import add_rules_arguments, check_output
from pomcp_jax.learn.rule_file import PROVE, STRATEGIES, LearnOptions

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
    parser.add_argument("--strategy", default="usc", choices=STRATEGIES,
                        help="clingo --opt-strategy for the candidate pools (usc: "
                             "core-guided, it also proves a lower bound when stopped)")
    parser.add_argument("--prove", default="bounds", choices=PROVE,
                        help="how heads left open are proven: bounds (the exact reductions' "
                             "bounds and clingo) or lp: then the cut LP, reduced-cost fixing "
                             "and clingo on the candidates it keeps, within each head's "
                             "--time-limit (minutes per open head on 200 episodes: raise "
                             "--time-limit and --time-budget; pip install highspy, the prove "
                             "extra, to keep the LP's basis between rounds)")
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


def options_from_args(args: argparse.Namespace) -> LearnOptions:
    return LearnOptions(
        select=args.select, quantile=args.quantile, fraction=args.fraction, seed=args.seed,
        bias=args.bias, max_body=args.max_body, time_limit=args.time_limit,
        time_budget=args.time_budget, conflict_limit=args.conflict_limit,
        strategy=args.strategy, penalty=args.penalty, workers=args.workers,
        prove=args.prove)


def main(args: argparse.Namespace) -> int:
    from pomcp_jax.commands._common import consts_from_args, write_json
    from pomcp_jax.learn.rule_file import learn_rule_file

    check_output(args.out, "--out")

    def examples(data) -> None:
        e = data.examples
        print(f"{args.traces}: {data.traces.num_episodes} episodes, kept "
              f"{e.info['episodes_kept']} ({e.info['selection']}), "
              f"{e.raw_examples} examples, {e.merged_examples} after merging")
        if args.export_ilasp:
            from pomcp_jax.learn.ilasp import export_tasks

            paths = export_tasks(e, data.bias, data.domain.signature, args.export_ilasp)
            print(f"wrote {len(paths)} ILASP tasks to {args.export_ilasp}")

    def progress(h) -> None:
        state = f"optimal ({h.proof})" if h.optimal else f"bound {h.bound} gap {h.gap}"
        print(f"  {h.head:<9} |S_M| {h.space:>7}  distinct {h.distinct:>6}  left "
              f"{h.sizes.get('left', 0):>6}  rules {len(h.rules)}  not covered "
              f"{h.uncovered}/{h.total}  cost {h.cost} {state}  "
              f"{h.seconds['space'] + h.seconds['coverage'] + h.seconds['selection']:.2f} s",
              flush=True)

    learned = learn_rule_file(args.traces, args.out, options_from_args(args),
                              domain_name=args.domain, reference=args.reference,
                              consts=consts_from_args(args), on_examples=examples,
                              progress=progress)
    report = learned.report
    if args.reference:
        print(f"rule distance to {args.reference}: {report['distance_total']} (normalized "
              f"{report['distance_normalized']:.3f}); per head "
              + ", ".join(f"{h} {d['distance']}" for h, d in report["distance"].items()))
    s = learned.result.seconds
    print(f"non-covered: {100 * learned.result.uncovered_fraction:.1f} %; stages: "
          + ", ".join(f"{k} {v:.2f} s" for k, v in s.items()) + f"; wrote {args.out}")
    if args.json:
        write_json(args.json, report)
    return 0
