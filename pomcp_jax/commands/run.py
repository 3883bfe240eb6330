"""`pomcp-jax run`: play episodes with POMCP and print returns and timings."""

from __future__ import annotations

import argparse

from pomcp_jax.commands._common import (
    add_domain_arguments,
    add_planner_arguments,
    add_process_arguments,
    add_run_arguments,
    config_from_args,
    domain_from_args,
    write_json,
)

HELP = "play batched POMCP episodes and print returns, timings and depletions"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_domain_arguments(parser)
    add_planner_arguments(parser)
    add_run_arguments(parser)
    add_process_arguments(parser)
    parser.add_argument("--json", metavar="OUT", help="also write the summary as JSON")


def format_summary(s: dict) -> str:
    """The summary table printed by `run` (and reused by other commands)."""
    processes = f"{s['processes']} processes x " if s.get("processes", 1) > 1 else ""
    rows = [
        ("domain", f"{s['domain']} {s['domain_params']}"),
        ("knowledge", (f"tree {s['config']['tree_knowledge']}, rollout "
                       f"{s['config']['rollout_knowledge']}"
                       + (f", rules {s['config']['rules']}" if s["config"]["rules"] else "")
                       + (f", policy {s['config']['policy']}" if s["config"].get("policy")
                          else ""))),
        ("episodes / sims / particles", f"{s['episodes']} / {s['sims']} / {s['particles']}"),
        ("discounted return", _mean_std(s, "discounted_return")),
        ("undiscounted return", _mean_std(s, "undiscounted_return")),
        ("steps per episode", f"{s['steps_mean']:.1f}"),
        ("compile / run seconds", f"{s['compile_s']:.2f} / {s['run_s']:.2f}"),
        ("simulations per second", (f"{s['sims_per_s']:,.0f} ({processes}{s['workers']} "
                                    f"worker(s), {s['devices']} device(s) each)")),
        ("particle depletions", f"{s['depletions']}"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def _mean_std(s: dict, name: str) -> str:
    return (f"{s[name + '_mean']:.3f} ± {s[name + '_std']:.3f} (std), "
            f"± {s[name + '_stderr']:.3f} (stderr)")


def main(args: argparse.Namespace) -> int:
    from pomcp_jax.evaluate import default_workers, evaluate

    domain = domain_from_args(args)
    config = config_from_args(args, domain)
    evaluation = evaluate(domain, config, seed=args.seed, episodes=args.episodes,
                          batch=args.batch, workers=args.workers or default_workers(),
                          lanes=args.lanes, progress=not args.no_progress)
    summary = evaluation.summary()
    print(format_summary(summary))
    if args.json:
        write_json(args.json, summary)
    return 0
