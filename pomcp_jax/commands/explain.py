"""`pomcp-jax explain`: why the planner did what it did, step by step, in the rules' terms."""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np

from pomcp_jax.commands._common import (
    add_domain_arguments,
    add_planner_arguments,
    add_run_arguments,
    check_output,
    config_from_args,
    consts_from_args,
    domain_from_args,
    write_json,
)

HELP = ("play episodes with a rule prior and print, per real step, the root features as ASP "
        "facts, the suggested actions, the rules that fired and the action taken (with "
        "--tree-knowledge policy: the policy's probabilities and suggested set)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_domain_arguments(parser)
    add_planner_arguments(parser)
    add_run_arguments(parser)
    parser.add_argument("--first-episode", type=int, default=0,
                        help="index of the first episode (0): with the same --seed, episode "
                             "K of any run or sweep cell is the same instance")
    parser.set_defaults(episodes=1, tree_knowledge="rules")
    g = parser.add_argument_group("search tree")
    g.add_argument("--tree-out", metavar="FILE",
                   help="write the search tree of one step of the first episode (--first-episode) "
                        "to FILE.json and FILE.dot (a .json or .dot suffix of FILE is dropped "
                        "first)")
    g.add_argument("--tree-step", type=int, default=0, metavar="K",
                   help="the real step whose tree --tree-out writes (0, the first)")
    g.add_argument("--tree-depth", type=int, default=2, metavar="D",
                   help="edges below the root that --tree-out keeps (2)")
    g.add_argument("--tree-top-k", type=int, default=3, metavar="K",
                   help="the most visited actions kept per node, and observation branches "
                        "per action (3)")


def main(args: argparse.Namespace) -> int:
    from pomcp_jax.asp import compile_rules, context_facts
    from pomcp_jax.asp.host import undeclared
    from pomcp_jax.evaluate import evaluate

    if not (args.rules or args.policy):
        raise ValueError("explain needs --rules FILE (or --tree-knowledge policy --policy "
                         "FILE)")
    tree_base = _tree_base(args)
    domain = domain_from_args(args)
    config = config_from_args(args, domain, record_features=True)
    rules = (compile_rules(args.rules, domain.signature, consts=consts_from_args(args))
             if args.rules else None)
    if args.first_episode < 0:
        raise ValueError(f"--first-episode must be >= 0, got {args.first_episode}")
    run = evaluate(domain, config, seed=args.seed, episodes=args.episodes, workers=1,
                   lanes=args.lanes,
                   first_episode=args.first_episode, progress=not args.no_progress)
    r = run.results
    names = domain.action_names
    for e in range(r.steps.shape[0]):
        print(f"episode {args.first_episode + e}: discounted return {r.discounted_return[e]:.2f}, "
              f"{r.steps[e]} steps, knowledge {config.tree_knowledge}")
        for t in range(int(r.steps[e])):
            features = {k: v[e, t] for k, v in r.features.items()}
            print(f"step {t}: took {names[r.actions[e, t]]} -> reward {r.rewards[e, t]:g}, "
                  f"observation {r.observations[e, t]}")
            print(f"  features: {context_facts(features, domain.signature)}")
            if rules is None:
                print("  " + _policy_line(config.policy, features, names))
                continue
            mask, derived = rules.evaluate({k: np.asarray(v)[None] for k, v in
                                            features.items()}, np)
            suggested = [names[a] for a in np.flatnonzero(mask[0])]
            hidden = undeclared(dict(rules.declared), domain.signature, features)
            if hidden:
                print(f"  not declared #external (false for the rules): {', '.join(hidden)}")
            print(f"  suggested: {', '.join(suggested) or '(none)'}")
            for loc, head, atoms in rules.fired(features):
                shown = ", ".join(_atom(head, a) for a in atoms)
                print(f"  fired {loc}: {shown}")
            chosen = [_atom(name, a) for name, table in derived.items()
                      for a in map(tuple, np.argwhere(table[0]))]
            print(f"  derived (brave): {', '.join(chosen) or '(none)'}")
    if tree_base:
        _write_tree(tree_base, args, domain, config, rules, r)
    return 0


def _policy_line(policy, features: dict, names: tuple[str, ...]) -> str:
    """The policy's probabilities (all actions; the search restricts them to the legal
    ones) and the top-ranked actions, for one step."""
    import jax

    probs = np.asarray(jax.nn.softmax(policy.logits(features)))
    ranked = np.argsort(-probs)[:3]
    return "policy: " + ", ".join(f"{names[a]} {probs[a]:.2f}" for a in ranked)


def _tree_base(args: argparse.Namespace) -> str | None:
    """FILE of `--tree-out FILE` without a .json / .dot suffix, checked writable; the
    tree options checked in range."""
    for flag, value, low in (("--tree-step", args.tree_step, 0),
                             ("--tree-depth", args.tree_depth, 0),
                             ("--tree-top-k", args.tree_top_k, 1)):
        if value < low:
            raise ValueError(f"{flag} must be >= {low}, got {value}")
    if not args.tree_out:
        return None
    base, ext = os.path.splitext(args.tree_out)
    base = base if ext in (".json", ".dot") else args.tree_out
    for suffix in (".json", ".dot"):
        check_output(base + suffix, "--tree-out")
    return base


def _write_tree(base: str, args: argparse.Namespace, domain, config, rules, r) -> None:
    """The tree of step `--tree-step` of the run's first episode as BASE.json and BASE.dot."""
    from pomcp_jax.inspect_tree import action_atoms, step_tree, tree_dict, tree_dot

    step, episode = args.tree_step, args.first_episode
    if step >= int(r.steps[0]):
        raise ValueError(f"--tree-step {step}: episode {episode} has steps "
                         f"0..{int(r.steps[0]) - 1}")
    tree, chosen = step_tree(domain, config, seed=args.seed, episode=episode, step=step,
                             actions=[int(a) for a in r.actions[0, :step]])
    names = action_atoms(domain)
    doc = tree_dict(tree, names, max_depth=args.tree_depth, top_k=args.tree_top_k,
                    prior_visits=config.pseudo_visits[0])
    features = {k: v[0, step] for k, v in r.features.items()}
    fired = [f"{loc}: " + ", ".join(_atom(head, a) for a in atoms)
             for loc, head, atoms in (rules.fired(features) if rules else [])]
    taken = names[int(r.actions[0, step])]
    doc = {"episode": episode, "step": step, "action_taken": taken,
           "action_chosen_from_tree": names[chosen], "rules_fired": fired, **doc}
    write_json(base + ".json", doc)
    title = f"episode {episode}, step {step}: took {taken}" + "".join(f"\nfired {f}" for f in fired)
    with open(base + ".dot", "w") as f:
        f.write(tree_dot(doc, title))
    print(f"search tree of step {step}: {base}.json, {base}.dot ({len(doc['nodes'])} of "
          f"{doc['num_nodes']} nodes)")
    if chosen != int(r.actions[0, step]):
        print(f"pomcp-jax: warning: the tree recomputed for step {step} picks "
              f"{names[chosen]}, the episode took {taken} (XLA rounding differs outside the "
              "whole-episode function)", file=sys.stderr)


def _atom(name: str, args: tuple[int, ...]) -> str:
    name = name.split("/")[0]
    return f"{name}({','.join(map(str, args))})" if args else name
