"""`pomcp-jax domains`: list the domains and their parameters."""

from __future__ import annotations

import argparse

HELP = "list the domains, their options and their constants"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    del parser


def main(args: argparse.Namespace) -> int:
    import domains

    for name, (_, _, options) in domains.DOMAINS.items():
        d = domains.make(name)
        print(f"{name}: actions {d.num_actions} ({', '.join(d.action_names)}), "
              f"observations {d.num_observations}, discount {d.discount}, "
              f"reward range {d.reward_range}, max steps {d.max_steps}")
        for option, spec in options.items():
            print(f"  --{option.replace('_', '-'):<16} {spec.help}")
        if d.signature is not None:
            feats = ", ".join(p.name + (f"({','.join(p.args + ((p.value,) if p.value else ()))})"
                                        if p.arity else "") for p in d.signature.features)
            print(f"  features: {feats}")
    return 0
