"""Options shared by the commands that build a domain or a planner."""

from __future__ import annotations

import argparse
import json
import os

from pomcp_jax.action_selection import PRIOR_FORMS
from pomcp_jax.config import (
    PRIOR_FORM_DEFAULT,
    ROLLOUT_KNOWLEDGE,
    TREE_KNOWLEDGE,
    PlannerConfig,
    RulePrior,
)


def add_domain_arguments(parser: argparse.ArgumentParser, required: bool = True) -> None:
    g = parser.add_argument_group("domain")
    g.add_argument("--domain", required=required, choices=("rocksample", "battery", "tiger"),
                         help="the POMDP")
    g.add_argument("--layout", help="rocksample: paper-12x4, paper-24x4, classic-7x8, "
                   "classic-11x11")
    g.add_argument("--size", type=int, help="rocksample: grid size N (random instances)")
    g.add_argument("--rocks", type=int, help="rocksample: number of rocks M")
    g.add_argument("--half-efficiency", type=float, help="rocksample: sensor distance H")
    g.add_argument("--length", type=int, help="battery: path length L")
    g.add_argument("--guess-rounding", choices=("cumulative", "per-level"),
                   help="battery: guess(L,V) as floor(P(level >= L)) (cumulative, default) "
                        "or as the sum of floored per-level percentages (per-level, as the "
                        "authors' host program computes it)")


def domain_from_args(args: argparse.Namespace):
    import domains

    known = {name: set(spec[2]) for name, spec in domains.DOMAINS.items()}
    options = {k: getattr(args, k, None) for k in known[args.domain]}
    given = {k for k, v in vars(args).items() if v is not None}
    foreign = set().union(*known.values()) & given - set(options)
    if foreign:
        names = ", ".join("--" + f.replace("_", "-") for f in sorted(foreign))
        raise ValueError(f"{names} does not apply to domain {args.domain!r}")
    return domains.make(args.domain, **options)


def add_planner_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("planner")
    g.add_argument("--sims", type=int, default=4096, help="simulations per step (4096)")
    g.add_argument("--particles", type=int, help="belief particles (default = --sims)")
    g.add_argument("--tree-knowledge", default="legal", choices=TREE_KNOWLEDGE)
    g.add_argument("--rollout-knowledge", default="legal", choices=ROLLOUT_KNOWLEDGE)
    g.add_argument("--rules", help="ASP rule file for --tree-knowledge rules")
    g.add_argument("--rules-engine", default="compiled", choices=("compiled", "clingo"),
                   help="evaluate rules as compiled arrays (default) or by calling clingo "
                        "at every new node (the paper's slow path)")
    add_prior_arguments(g)
    g.add_argument("--exploration", type=float, help="UCB constant c (default: reward range)")
    g.add_argument("--max-depth", type=int, help="simulation horizon (default: domain's)")


def add_prior_arguments(group) -> None:
    """The tree prior's options: form, count, value and depth."""
    group.add_argument(
        "--prior-form", default=PRIOR_FORM_DEFAULT, choices=PRIOR_FORMS,
        help="how suggested actions steer the search: visits (the paper's pseudo-visits), "
             "mean (pseudo-visits at the node's mean return), puct (an exploration bonus) "
             f"or unprune (progressive unpruning); default {PRIOR_FORM_DEFAULT}")
    group.add_argument(
        "--prior-count", type=float, default=10.0,
        help="visits, mean: N(ha) of suggested actions; puct: their extra weight in pi; "
             "unprune: a node's visits before the other actions join (10)")
    group.add_argument(
        "--prior-value", type=float,
        help="visits: V(ha) of suggested actions (default: c, the UCB constant)")
    group.add_argument(
        "--prior-depth", type=_depth, metavar="D",
        help="the deepest nodes with the prior: 0 = the root only, D = up to D edges below "
             "it, all = every node (default: all)")


def _depth(text: str) -> int | None:
    if text == "all":
        return None
    try:
        depth = int(text)
    except ValueError:
        depth = -1
    if depth < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0 or 'all', got {text!r}")
    return depth


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("run")
    g.add_argument("--episodes", type=int, default=50, help="episodes (50)")
    g.add_argument("--seed", type=int, default=0, help="seed of instances and planner (0)")
    g.add_argument("--batch", type=int, help="episodes per jitted call (default: automatic)")
    g.add_argument("--workers", type=int,
                         help="processes (default: one per core on CPU, 1 on accelerators)")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")


def rule_prior(path: str, domain, engine: str = "compiled") -> RulePrior:
    """The rule file at `path` as a planner prior (compiled, or clingo via a callback)."""
    if domain.signature is None:
        raise ValueError(f"domain {domain.name!r} has no feature map, so no rules")
    if not os.path.exists(path):
        raise ValueError(f"rules file not found: {path}")
    return RulePrior.from_file(path, domain.signature, domain.num_actions, engine)


def config_from_args(args: argparse.Namespace, domain, **overrides) -> PlannerConfig:
    """The validated planner config the options describe."""
    if args.rules and args.tree_knowledge != "rules":
        raise ValueError("--rules needs --tree-knowledge rules")
    rules = rule_prior(args.rules, domain, args.rules_engine) if args.rules else None
    config = PlannerConfig(
        num_simulations=args.sims, num_particles=args.particles,
        tree_knowledge=args.tree_knowledge, rollout_knowledge=args.rollout_knowledge,
        exploration=args.exploration, prior_form=args.prior_form,
        prior_count=args.prior_count, prior_value=args.prior_value,
        prior_depth=args.prior_depth, rules=rules, max_depth=args.max_depth, **overrides)
    return config.validate(domain)


def write_json(path: str, obj) -> None:
    directory = os.path.dirname(path)
    if directory:
        os.makedirs(directory, exist_ok=True)
    with open(path, "w") as f:
        json.dump(obj, f, indent=2, default=str)
        f.write("\n")
