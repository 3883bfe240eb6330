"""`pomcp-jax explain`: why the planner did what it did, step by step, in the rules' terms."""

from __future__ import annotations

import argparse

import numpy as np

from pomcp_jax.commands._common import (
    add_domain_arguments,
    add_planner_arguments,
    add_run_arguments,
    config_from_args,
    consts_from_args,
    domain_from_args,
)

HELP = ("play episodes with a rule prior and print, per real step, the root features as ASP "
        "facts, the suggested actions, the rules that fired and the action taken (with "
        "--tree-knowledge policy: the policy's probabilities and suggested set)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_domain_arguments(parser)
    add_planner_arguments(parser)
    add_run_arguments(parser)
    parser.set_defaults(episodes=1, tree_knowledge="rules")


def main(args: argparse.Namespace) -> int:
    from pomcp_jax.asp import compile_rules, context_facts
    from pomcp_jax.asp.host import undeclared
    from pomcp_jax.evaluate import evaluate

    if not (args.rules or args.policy):
        raise ValueError("explain needs --rules FILE (or --tree-knowledge policy --policy "
                         "FILE)")
    domain = domain_from_args(args)
    config = config_from_args(args, domain, record_features=True)
    rules = (compile_rules(args.rules, domain.signature, consts=consts_from_args(args))
             if args.rules else None)
    run = evaluate(domain, config, seed=args.seed, episodes=args.episodes, workers=1,
                   progress=not args.no_progress)
    r = run.results
    names = domain.action_names
    for e in range(r.steps.shape[0]):
        print(f"episode {e}: discounted return {r.discounted_return[e]:.2f}, "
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
    return 0


def _policy_line(policy, features: dict, names: tuple[str, ...]) -> str:
    """The policy's probabilities (all actions; the search restricts them to the legal
    ones) and the top-ranked actions, for one step."""
    import jax

    probs = np.asarray(jax.nn.softmax(policy.logits(features)))
    ranked = np.argsort(-probs)[:3]
    return "policy: " + ", ".join(f"{names[a]} {probs[a]:.2f}" for a in ranked)


def _atom(name: str, args: tuple[int, ...]) -> str:
    name = name.split("/")[0]
    return f"{name}({','.join(map(str, args))})" if args else name
