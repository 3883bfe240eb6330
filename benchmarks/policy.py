"""The cost of a policy network prior in the search: plain POMCP vs the rule prior vs it.

Times one root search of RockSample paper-12x4 or Battery L = 35 (`--domain`; legal
rollouts) side by side in one process, alternating the variants: "plain" (legal knowledge),
"rules" (the paper's rules, PUCT), "policy" (the network's softmax, PUCT), "policy:visits"
(its top action as pseudo-visits), "policy@2" and "policy@0" (the network's softmax at
nodes up to depth 2 or at the root only; it is evaluated nowhere else) and "policy:off",
which evaluates the network at every new node and stores its distribution exactly as
"policy" does but suggests nothing (a probability above 1): the same tree as plain POMCP,
so its ratio is the cost of the network alone. An applied prior also changes the tree (the
descent column), which changes the cost of the search.
The network is `--policy FILE` (from `pomcp-jax train-policy`), else a randomly
initialised one of `--hidden` width (its cost is the same; its tree is not).
Run: `python benchmarks/policy.py [--domain battery] [--sims 12 15] [--repeats 7]
[--policy FILE]`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import numpy as np
from _timing import paper_12x4, pin_to_one_core, side_by_side, side_by_side_header

import domains
from pomcp_jax.config import PlannerConfig, RulePrior
from pomcp_jax.neural import PolicyPrior, feature_layout
from pomcp_jax.neural.network import init_params
from pomcp_jax.neural.train import TrainOptions

RULES = Path(__file__).resolve().parent.parent / "rules"


class _Unapplied(PolicyPrior):
    """The policy's network and distribution, with a suggested set that is empty at run
    time (no probability exceeds 1) but that XLA cannot fold away."""

    def suggested(self, probabilities, legal):
        return legal & (probabilities > 2.0)


def variants(domain, sims: int, policy: PolicyPrior) -> dict[str, PlannerConfig]:
    rules = RulePrior.from_file(str(RULES / f"{domain.name}_paper.lp"), domain.signature,
                                domain.num_actions)
    off = _Unapplied(policy.params, policy.layout, name="unapplied")
    plain = PlannerConfig(num_simulations=sims)
    return {"plain": plain,
            "rules": PlannerConfig(num_simulations=sims, tree_knowledge="rules", rules=rules),
            "policy:off": PlannerConfig(num_simulations=sims, tree_knowledge="policy",
                                        policy=off),
            "policy": PlannerConfig(num_simulations=sims, tree_knowledge="policy",
                                    policy=policy),
            "policy:visits": PlannerConfig(num_simulations=sims, tree_knowledge="policy",
                                           policy=policy, prior_form="visits"),
            # the network evaluated only where it acts (`prior.node_prior`)
            "policy@2": PlannerConfig(num_simulations=sims, tree_knowledge="policy",
                                      policy=policy, prior_depth=2),
            "policy@0": PlannerConfig(num_simulations=sims, tree_knowledge="policy",
                                      policy=policy, prior_depth=0)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", choices=["rocksample", "battery"], default="rocksample",
                        help="RockSample paper-12x4 (default) or Battery L = 35")
    parser.add_argument("--sims", type=int, nargs="+", default=[12, 15])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--policy", help="policy file (default: a random network)")
    parser.add_argument("--hidden", type=int, default=TrainOptions.hidden,
                        help=f"random network's width ({TrainOptions.hidden})")
    parser.add_argument("--unpinned", action="store_true",
                        help="use every core (default: pinned to one, as the workers are)")
    args = parser.parse_args()
    print(pin_to_one_core(not args.unpinned))
    domain = paper_12x4() if args.domain == "rocksample" else domains.make("battery", length=35)
    if args.policy:
        policy = PolicyPrior.from_file(args.policy, domain.name, domain.signature,
                                       domain.num_actions)
    else:
        layout = feature_layout(domain.signature, domain.num_actions)
        params = jax.tree_util.tree_map(np.asarray, init_params(
            jax.random.key(0), layout, args.hidden))
        policy = PolicyPrior(params, layout, name=f"random, hidden {args.hidden}")
    print(f"network: {policy.name}")
    print(side_by_side_header())
    for log2 in args.sims:
        side_by_side(domain, variants(domain, 2 ** log2, policy), args.repeats)


if __name__ == "__main__":
    main()
