"""The cost of the rule prior: plain POMCP vs compiled rules vs clingo at every new node.

Times one root search of RockSample paper-12x4 (legal tree and rollout knowledge, the
paper's rules as prior) side by side in one process, alternating the variants so that
machine noise hits them alike, and reports best-of-N times and the ratios to plain POMCP.

A prior changes the tree it guides (at 2^15 the paper's rules make descents deeper, and a
descent step costs more than a rollout step), so an applied prior mixes the cost of the rules with
the cost of a different search. Each form (`--prior-form`: visits, puct, unprune) runs twice:
applied, and as FORM:off, which computes every node's summary, features, mask and prior
score exactly as FORM does but discards the mask at run time: the same tree as plain
POMCP, so its ratio is the cost of that form's machinery alone. "root" is the visits form at
the root only (the authors' scope).
The mean descent length (tree edges per simulation) is printed beside each variant.
Run: `python benchmarks/rules.py [--sims 12 15] [--clingo-sims 10 12] [--repeats 7]`.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import jax
from _timing import paper_12x4, pin_to_one_core, side_by_side, side_by_side_header

from pomcp_jax.asp import ClingoEngine, random_contexts
from pomcp_jax.config import PlannerConfig, RulePrior

RULES = str(Path(__file__).resolve().parent.parent / "rules" / "rocksample_paper.lp")


# name -> (engine, prior form, prior depth) of the paper's rules; NAME:off is NAME with the
# mask discarded at run time (the cost of that form's machinery on plain POMCP's tree)
RULED = {"visits": ("compiled", "visits", None), "puct": ("compiled", "puct", None),
         "unprune": ("compiled", "unprune", None), "root": ("compiled", "visits", 0),
         "clingo": ("clingo", "visits", None)}
FORMS = ("visits:off", "visits", "puct:off", "puct", "unprune:off", "unprune", "root")


def variant(domain, sims: int, name: str) -> PlannerConfig:
    """"plain" (legal knowledge), or the paper's rules as RULED[name] (":off" unapplied)."""
    if name == "plain":
        return PlannerConfig(num_simulations=sims)
    base, _, off = name.partition(":")
    engine, form, depth = RULED[base]
    prior = RulePrior.from_file(RULES, domain.signature, domain.num_actions, engine)
    if off:
        # False at run time (no more than 100 % of the rocks are sampled), so XLA cannot
        # fold the mask away; elementwise over the actions, like `prior.suggested_actions`,
        # so that XLA fuses it as it fuses the applied mask.
        rules = prior.fn

        def unapplied(f):
            mask, never = rules(f), f["num_sampled"] > 100
            return jax.numpy.stack([mask[a] & never for a in range(domain.num_actions)])
        prior = RulePrior(unapplied, "unapplied")
    return PlannerConfig(num_simulations=sims, tree_knowledge="rules", rules=prior,
                         prior_form=form, prior_depth=depth)


def clingo_us_per_call(domain, calls: int = 2000) -> float:
    engine = ClingoEngine(RULES, domain.signature, domain.num_actions)
    contexts = random_contexts(domain.signature, calls, seed=0)
    one = [{k: v[i] for k, v in contexts.items()} for i in range(calls)]
    t0 = time.perf_counter()
    for features in one:
        engine(features)
    return (time.perf_counter() - t0) / calls * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sims", type=int, nargs="+", default=[12, 15])
    parser.add_argument("--clingo-sims", type=int, nargs="+", default=[10, 12])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--unpinned", action="store_true",
                        help="use every core (default: pinned to one, as the workers are)")
    args = parser.parse_args()
    print(pin_to_one_core(not args.unpinned))
    domain = paper_12x4()
    print(f"clingo engine, direct calls on random contexts: "
          f"{clingo_us_per_call(domain):.0f} us per call")
    print(side_by_side_header())
    for log2 in sorted(set(args.sims) | set(args.clingo_sims)):
        sims = 2 ** log2
        names = (["plain"] + (list(FORMS) if log2 in args.sims else [])
                 + (["clingo"] if log2 in args.clingo_sims else []))
        side_by_side(domain, {name: variant(domain, sims, name) for name in names},
                     args.repeats)

if __name__ == "__main__":
    main()
