"""Options shared by the commands that build a domain or a planner."""

from __future__ import annotations

import argparse
import json
import math
import os
import socket
import subprocess
import sys
import time

from pomcp_jax import shipped
from pomcp_jax.action_selection import PRIOR_FORMS
from pomcp_jax.config import (
    DEFAULT_SIMS,
    ROLLOUT_KNOWLEDGE,
    TREE_KNOWLEDGE,
    PlannerConfig,
    RulePrior,
)


def _domain_name(text: str) -> str:
    """A built-in domain or a plugin's package.module:factory (imported later, when used):
    a misspelt built-in is an option error naming --domain."""
    import domains

    if ":" not in text and text not in domains.DOMAINS:
        raise argparse.ArgumentTypeError(
            f"unknown domain {text!r}; choose from {', '.join(domains.DOMAINS)} or give "
            "your own as package.module:factory")
    return text


def add_domain_arguments(parser: argparse.ArgumentParser, required: bool = True) -> None:
    """`--domain` and every domain's options (`domains.DOMAINS`), e.g. `--size`."""
    import domains

    g = parser.add_argument_group("domain")
    g.add_argument("--domain", required=required, metavar="NAME", type=_domain_name,
                   help="the POMDP: rocksample, battery, tiger, or your own as "
                        "package.module:factory (docs/new_domain.md)")
    added = set()
    for name, (_, _, options) in domains.DOMAINS.items():
        for option, spec in options.items():
            if option not in added:  # an option two domains share is one flag
                added.add(option)
                g.add_argument("--" + option.replace("_", "-"), type=spec.type,
                               choices=spec.choices, help=f"{name}: {spec.help}")


def domain_from_args(args: argparse.Namespace):
    """The domain `--domain` names, built from the domain options given. A plugin
    (`package.module:factory`) gets those of its factory's keyword parameters."""
    import domains

    flags = set().union(*(options for _, _, options in domains.DOMAINS.values()))
    given = {k for k in flags if getattr(args, k, None) is not None}
    foreign = given - set(domains.option_names(args.domain))
    if foreign:
        names = ", ".join("--" + f.replace("_", "-") for f in sorted(foreign))
        raise ValueError(f"{names} does not apply to domain {args.domain!r}")
    return domains.make(args.domain, **{k: getattr(args, k) for k in given})


def add_planner_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("planner")
    g.add_argument("--sims", type=int, default=DEFAULT_SIMS,
                   help=f"simulations per step ({DEFAULT_SIMS})")
    g.add_argument("--particles", type=int, help="belief particles (default = --sims)")
    g.add_argument("--tree-knowledge", default="legal", choices=TREE_KNOWLEDGE)
    g.add_argument("--rollout-knowledge", choices=ROLLOUT_KNOWLEDGE,
                   help="what rollouts draw from (default: the domain's, legal for most)")
    g.add_argument("--rules", help="ASP rule file for --tree-knowledge rules")
    add_rules_arguments(g)
    g.add_argument("--rules-engine", default="compiled", choices=("compiled", "clingo"),
                   help="evaluate rules as compiled arrays (default) or by calling clingo "
                        "at every new node (the paper's slow path)")
    add_policy_arguments(g)
    add_prior_arguments(g)
    g.add_argument("--exploration", type=float, help="UCB constant c (default: reward range)")
    g.add_argument("--max-depth", type=int, help="simulation horizon (default: domain's)")
    add_sim_batch_argument(g)


def add_sim_batch_argument(group) -> None:
    group.add_argument(
        "--sim-batch", type=int, default=1, metavar="K",
        help="simulations run together within one tree: K descents under a virtual loss, "
             "then their K rollouts vmapped (1: sequential POMCP, the default; must divide "
             "--sims)")


def add_policy_arguments(group) -> None:
    """`--policy FILE` and how its suggested set is drawn (`--policy-top`, `--policy-threshold`)."""
    group.add_argument("--policy", help="policy network file (from `pomcp-jax train-policy`) "
                                        "for --tree-knowledge policy")
    group.add_argument("--policy-top", type=int, default=1, metavar="K",
                       help="the visits, mean and unprune forms suggest the K most probable "
                            "legal actions (1)")
    group.add_argument("--policy-threshold", type=float, metavar="P",
                       help="instead of --policy-top: suggest the legal actions of "
                            "probability >= P")


def policy_prior(path: str, domain, top: int = 1, threshold: float | None = None):
    """The policy file at `path` as a planner prior for `domain`."""
    from pomcp_jax.neural.prior import PolicyPrior

    if domain.signature is None:
        raise ValueError(f"domain {domain.name!r} has no feature map, so no policy")
    return PolicyPrior.from_file(path, domain.name, domain.signature, domain.num_actions,
                                 top, threshold)


def add_prior_arguments(group) -> None:
    """The tree prior's options: form, count, value and depth."""
    group.add_argument(
        "--prior-form", choices=PRIOR_FORMS,
        help="how suggested actions steer the search: visits (the paper's pseudo-visits), "
             "mean (pseudo-visits at the node's mean return), puct (an exploration bonus) "
             "or unprune (progressive unpruning); default: puct for rules, visits for "
             "preferred knowledge")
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
    g.add_argument("--episodes", type=int, default=50, help="episodes (%(default)s)")
    g.add_argument("--seed", type=int, default=0, help="seed of instances and planner (0)")
    g.add_argument("--batch", type=int, help="episodes per jitted call (default: automatic)")
    g.add_argument("--lanes", type=int,
                   help="episodes vmapped together per device (default: 1 on CPU, 64 on "
                        "accelerators); the episodes are the same for any value")
    g.add_argument("--workers", type=int,
                   help="processes (default: one per core on CPU, 1 on accelerators)")
    g.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_process_arguments(parser: argparse.ArgumentParser) -> None:
    """Multi-process runs (`pomcp_jax.distributed`): the episodes shared between processes,
    the results the same as one process's, episode for episode."""
    g = parser.add_argument_group("several processes or hosts (JAX's multi-process runtime)")
    g.add_argument("--processes", type=int,
                   help="run as N coordinated processes on this host, the cores and the "
                        "episodes shared between them")
    g.add_argument("--coordinator", metavar="HOST:PORT",
                   help="join a run of several processes (one per host) coordinated by "
                        "process 0 at HOST:PORT; with --num-processes and --process-id")
    g.add_argument("--num-processes", type=int, help="processes in the run (--coordinator)")
    g.add_argument("--process-id", type=int,
                   help="this process's index, 0..N-1 (--coordinator); 0 prints and writes")


def start_processes(args: argparse.Namespace, argv: list[str]) -> int | None:
    """For a command with `add_process_arguments`: with --processes N > 1, runs the command
    line `argv` as N processes and returns their exit status; with --coordinator, joins
    this process to its run (only process 0 prints) and returns None, as without either."""
    from pomcp_jax import distributed

    if getattr(args, "list", False):
        return None  # listing cells plays nothing
    if (args.processes or 1) > 1:
        if args.coordinator:
            raise ValueError("--processes starts its own coordinator: give --processes or "
                             "--coordinator, not both")
        if getattr(args, "episodes", args.processes) < args.processes:
            raise ValueError(f"--episodes {args.episodes} cannot be shared by "
                             f"{args.processes} processes")
        return _launch_local(_without_option(argv, "--processes"), args.processes)
    if args.coordinator:
        if args.num_processes is None or args.process_id is None:
            raise ValueError("--coordinator needs --num-processes and --process-id")
        distributed.initialize(args.coordinator, args.num_processes, args.process_id)
        if not distributed.is_leader():
            # for the life of the process: the leader prints the same results
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115
    return None


def _launch_local(argv: list[str], processes: int) -> int:
    """Runs the command line `argv` (without --processes) as `processes` coordinated
    processes on this host, each with its share of the cores; returns the first nonzero
    exit status, else 0. Process 0's output is this one's; the others' stdout is dropped
    (it is the same) and their stderr kept. When one fails the others are stopped, since
    they would wait for it in the gather for ever."""
    with socket.socket() as s:  # a free port for the coordinator
        s.bind(("localhost", 0))
        port = s.getsockname()[1]
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    extra = ["--coordinator", f"localhost:{port}", "--num-processes", str(processes)]
    if "--workers" not in argv:
        extra += ["--workers", str(max(1, (cores or 1) // processes))]
    children = []
    for i in range(processes):
        quiet = ["--no-progress"] if i else []
        children.append(subprocess.Popen(
            [sys.executable, "-m", "pomcp_jax.cli", *argv, *extra, "--process-id", str(i),
             *quiet],
            stdout=None if i == 0 else subprocess.DEVNULL))
    try:
        while any(c.poll() is None for c in children):
            if any(c.poll() for c in children):
                break
            time.sleep(0.2)
    finally:
        for child in children:
            if child.poll() is None:
                child.kill()
    codes = [child.wait() for child in children]
    return next((c for c in codes if c), 0)


def _without_option(argv: list[str], flag: str) -> list[str]:
    """`argv` without `flag VALUE` and `flag=VALUE`."""
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg == flag:
            skip = True
        elif not arg.startswith(flag + "="):
            out.append(arg)
    return out


def add_rules_arguments(parser, verify: bool = True) -> None:
    """`--const NAME=VALUE` (repeatable) and, for commands that plan, `--no-verify`."""
    parser.add_argument("--const", action="append", default=[], metavar="NAME=VALUE",
                        help="set a rule file constant, as clingo's -c (overrides its "
                             "#const; repeatable)")
    if verify:
        parser.add_argument("--no-verify", action="store_true",
                      help="plan without first checking the compiled rules against "
                                 "clingo on random contexts")


def consts_from_args(args: argparse.Namespace) -> dict[str, int]:
    """The `--const NAME=VALUE` options as a dict (a later one wins, as clingo's -c)."""
    out = {}
    for item in getattr(args, "const", None) or ():
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = int(value.strip())
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise ValueError(f"--const {item}: expected NAME=VALUE with an integer VALUE "
                             "(e.g. --const num_rocks=4)")
    return out


def rule_prior(path: str, domain, engine: str = "compiled", consts: dict | None = None,
               verify: bool = True) -> RulePrior:
    """The rule file at `path` as a planner prior (compiled, or clingo via a callback),
    checked against clingo before planning unless `verify` is False."""
    if domain.signature is None:
        raise ValueError(f"domain {domain.name!r} has no feature map, so no rules")
    if not os.path.exists(shipped.find(path)):  # the same resolution as `verify RULES`
        raise ValueError(f"rules file not found: {path}")
    return RulePrior.from_file(path, domain.signature, domain.num_actions, engine,
                               consts=consts, verify=verify)


def config_from_args(args: argparse.Namespace, domain, **overrides) -> PlannerConfig:
    """The validated planner config the options describe."""
    if args.rules and args.tree_knowledge != "rules":
        raise ValueError("--rules needs --tree-knowledge rules")
    if args.const and not args.rules:
        raise ValueError("--const sets constants of a rule file: it needs --rules FILE")
    rules = rule_prior(args.rules, domain, args.rules_engine, consts_from_args(args),
                       not args.no_verify) if args.rules else None
    if args.policy and args.tree_knowledge != "policy":
        raise ValueError("--policy needs --tree-knowledge policy")
    policy = policy_prior(args.policy, domain, args.policy_top,
                          args.policy_threshold) if args.policy else None
    config = PlannerConfig(
        num_simulations=args.sims, num_particles=args.particles,
        tree_knowledge=args.tree_knowledge,
        rollout_knowledge=args.rollout_knowledge or getattr(domain, "rollout_knowledge",
                                                            "legal"),
        exploration=args.exploration, prior_form=args.prior_form,
        prior_count=args.prior_count, prior_value=args.prior_value,
        prior_depth=args.prior_depth, rules=rules, policy=policy, max_depth=args.max_depth,
        sim_batch=args.sim_batch, **overrides)
    return checked(config.validate(domain), domain, getattr(args, "batch", None))


def checked(config: PlannerConfig, domain, batch: int | None = None) -> PlannerConfig:
    """The validated config, refused when it cannot fit in memory, with a warning for a
    belief of one particle (every observation then either keeps or empties it)."""
    from pomcp_jax.memory import check_fits

    check_fits(domain, config, batch)
    if config.num_particles == 1:
        print("pomcp-jax: warning: --particles 1: the belief is a single state, so POMCP "
              "plans as if the state were known (and the belief empties on the first "
              "unlikely observation)", file=sys.stderr)
    return config


# flag -> (smallest allowed value, largest or None); checked for every command that has it
_INT_RANGES = {"seed": (0, 2**32 - 1), "workers": (1, None), "episodes": (1, None),
               "sims": (1, None), "particles": (1, None), "sim_batch": (1, None),
               "batch": (1, None), "lanes": (1, None), "processes": (1, None),
               "num_processes": (1, None), "process_id": (0, None), "max_depth": (1, None),
               "random": (0, None), "length": (1, None), "size": (1, None),
               "rocks": (1, None), "policy_top": (1, None)}
_FINITE = ("exploration", "prior_count", "prior_value", "half_efficiency",
           "policy_threshold")
_OUTPUT_FILES = ("json",)


def check_args(args: argparse.Namespace) -> None:
    """Every numeric option in range and every output path writable, before any work starts."""
    for name, (lo, hi) in _INT_RANGES.items():
        value = getattr(args, name, None)
        if value is None:
            continue
        flag = "--" + name.replace("_", "-")
        if value < lo or (hi is not None and value > hi):
            bound = f"between {lo} and {hi}" if hi is not None else f">= {lo}"
            raise ValueError(f"{flag} must be {bound}, got {value}")
    for name in _FINITE:
        value = getattr(args, name, None)
        if value is not None and not math.isfinite(value):
            raise ValueError(f"--{name.replace('_', '-')} must be a finite number, got {value}")
    for name in _OUTPUT_FILES:
        if getattr(args, name, None):
            check_output(getattr(args, name), f"--{name}")


def check_output(path: str, flag: str, directory: bool = False) -> None:
    """ValueError unless `path` can be written (a file, or with `directory` a folder)."""
    if os.path.isdir(path) and not directory:
        raise ValueError(f"{flag} {path}: is a directory (give a file name)")
    if os.path.exists(path) and directory and not os.path.isdir(path):
        raise ValueError(f"{flag} {path}: exists and is not a directory")
    parent = os.path.dirname(os.path.abspath(path))
    while not os.path.exists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise ValueError(f"{flag} {path}: {parent} is not a directory")
    target = path if os.path.exists(path) else parent
    if not os.access(target, os.W_OK):
        raise ValueError(f"{flag} {path}: not writable")


def write_json(path: str, obj) -> None:
    """Writes `obj` as JSON to `path`; in a multi-process run, process 0 only."""
    import jax

    if jax.process_index() != 0:
        return
    directory = os.path.dirname(path)
    if directory:
        os.makedirs(directory, exist_ok=True)
    with open(path, "w") as f:
        json.dump(obj, f, indent=2, default=str)
        f.write("\n")
