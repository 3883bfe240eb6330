"""`pomcp-jax compare`: the same episodes with and without a rule prior, side by side.

With `--policy FILE` a policy network prior joins them (after the rules when `--rules` is
given, else instead of them), and the paired difference is of the last two runs.
"""

from __future__ import annotations

import argparse
import dataclasses

from pomcp_jax.commands._common import (
    add_domain_arguments,
    add_policy_arguments,
    add_prior_arguments,
    add_process_arguments,
    add_rules_arguments,
    add_run_arguments,
    add_sim_batch_argument,
    checked,
    consts_from_args,
    policy_prior,
    rule_prior,
    write_json,
)
from pomcp_jax.stats import mean_ci95

HELP = ("paired comparison on the same instances: legal knowledge vs the rule prior and/or "
        "a policy network prior (defaults: paper-12x4, the paper's rules, 1024 simulations, "
        "10 episodes)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_domain_arguments(parser, required=False)
    add_run_arguments(parser)
    add_process_arguments(parser)
    parser.set_defaults(domain="rocksample", episodes=10)
    parser.add_argument("--rules", help="rule file (default: rules/<domain>_paper.lp)")
    add_rules_arguments(parser)
    parser.add_argument("--sims", type=int, default=1024, help="simulations per step (1024)")
    add_policy_arguments(parser)
    add_prior_arguments(parser)
    add_sim_batch_argument(parser)
    parser.add_argument("--json", metavar="OUT", help="also write both summaries as JSON")


def main(args: argparse.Namespace) -> int:
    from pomcp_jax.commands._common import domain_from_args
    from pomcp_jax.config import PlannerConfig
    from pomcp_jax.evaluate import default_workers, evaluate

    if args.domain == "rocksample" and not (args.layout or args.size):
        args.layout = "paper-12x4"
    domain = domain_from_args(args)
    legal = PlannerConfig(num_simulations=args.sims, sim_batch=args.sim_batch)
    guided = dataclasses.replace(
        legal, prior_form=args.prior_form, prior_count=args.prior_count,
        prior_value=args.prior_value, prior_depth=args.prior_depth)
    configs = {"legal": legal}
    if args.rules or not args.policy:
        prior = rule_prior(args.rules or f"rules/{domain.name}_paper.lp", domain,
                           consts=consts_from_args(args), verify=not args.no_verify)
        configs["rules"] = dataclasses.replace(guided, tree_knowledge="rules", rules=prior)
    if args.policy:
        policy = policy_prior(args.policy, domain, args.policy_top, args.policy_threshold)
        configs["policy"] = dataclasses.replace(guided, tree_knowledge="policy",
                                                policy=policy)
    for config in configs.values():
        checked(config.validate(domain), domain, args.batch)
    workers = args.workers or default_workers()
    runs = {}
    for name, config in configs.items():
        print(f"{name}: {args.episodes} episodes of {domain.name} at {args.sims} simulations")
        runs[name] = evaluate(domain, config, seed=args.seed, episodes=args.episodes,
                              batch=args.batch, workers=workers, lanes=args.lanes,
                              progress=not args.no_progress)
    print(format_comparison(runs))
    if args.json:
        write_json(args.json, {name: run.summary() for name, run in runs.items()})
    return 0


def format_comparison(runs: dict) -> str:
    """A table of returns and timings per run, plus the paired difference of the last two."""
    header = (f"{'knowledge':<10} {'discounted return':>26} {'steps':>6} {'compile s':>10} "
              f"{'run s':>8} {'sims/s':>10}")
    lines = [header]
    for name, run in runs.items():
        s = run.summary()
        lines.append(f"{name:<10} {s['discounted_return_mean']:>9.2f} ± "
                     f"{s['discounted_return_std']:5.2f} (se {s['discounted_return_stderr']:4.2f})"
                     f" {s['steps_mean']:>6.1f} {s['compile_s']:>10.2f} {s['run_s']:>8.2f} "
                     f"{s['sims_per_s']:>10,.0f}")
    (a_name, a), (b_name, b) = list(runs.items())[-2:]
    diff = b.results.discounted_return - a.results.discounted_return
    mean, low, high = mean_ci95(diff)
    lines.append(f"paired difference {b_name} - {a_name}: {mean:+.2f} "
                 f"(95% CI {low:+.2f} .. {high:+.2f}, n={len(diff)})")
    return "\n".join(lines)
