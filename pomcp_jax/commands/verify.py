"""`pomcp-jax verify RULES --domain D`: compiled mask vs clingo on many contexts.

Exit status 0 only with zero disagreements, 1 with disagreements, 2 for a file outside the
supported fragment (or any other user error).
"""

from __future__ import annotations

import sys
import time

HELP = "check that the compiled rule mask equals clingo's brave-optimal actions"


def add_domain_arguments(parser) -> None:
    parser.add_argument("--domain", required=True,
                        help="rocksample, battery, or your own as package.module:factory")
    parser.add_argument("--size", type=int, help="RockSample grid size N")
    parser.add_argument("--rocks", type=int, help="RockSample number of rocks M")
    parser.add_argument("--layout", help="RockSample named layout (e.g. paper-12x4)")
    parser.add_argument("--length", type=int, help="Battery path length L")


def make_signature(args):
    import domains

    domain = domains.make(args.domain, size=args.size, rocks=args.rocks, layout=args.layout,
                          length=args.length)
    if domain.signature is None:
        raise ValueError(f"domain {args.domain!r} has no feature signature (no rules apply)")
    return domain, domain.signature


def add_arguments(parser) -> None:
    from pomcp_jax.commands._common import add_rules_arguments

    parser.add_argument("rules", help="the .lp rule file")
    add_domain_arguments(parser)
    add_rules_arguments(parser, verify=False)
    parser.add_argument("--traces", help="a trace file whose contexts are checked too")
    parser.add_argument("--random", type=int, default=1000,
                        help="random contexts drawn from the signature (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random contexts")
    parser.add_argument("--examples", type=int, default=5,
                        help="disagreeing contexts to print (default 5)")


def warn_if_empty(compiled, path: str) -> None:
    """A file whose rules derive no shown action atom works, but suggests nothing: say so."""
    from pomcp_jax.asp.verify import SUGGESTS_NOTHING

    if compiled.suggests_nothing:
        print(f"pomcp-jax: warning: {path}: {SUGGESTS_NOTHING}", file=sys.stderr)


def main(args) -> int:
    import numpy as np

    from pomcp_jax.asp import compile_rules, random_contexts, verify_rules
    from pomcp_jax.commands._common import consts_from_args

    if args.random < 0:
        raise ValueError("--random must be >= 0")
    domain, signature = make_signature(args)
    t0 = time.perf_counter()
    compiled = compile_rules(args.rules, signature, num_actions=domain.num_actions,
                             consts=consts_from_args(args))
    warn_if_empty(compiled, args.rules)
    print(f"verify: compiled {args.rules} in {time.perf_counter() - t0:.1f} s; grounding "
          "once, then one solve per context", file=sys.stderr, flush=True)
    contexts = random_contexts(signature, args.random, args.seed)
    source = f"random contexts: {args.random} (seed {args.seed})"
    if args.traces is not None:
        from pomcp_jax.traces import trace_contexts

        traced = trace_contexts(args.traces, signature, domain.name)
        contexts = {k: np.concatenate([v, traced[k].astype(v.dtype)]) for k, v in
                    contexts.items()}
        source += f"; distinct trace contexts: {len(next(iter(traced.values())))}"
    def progress(done: int, total: int) -> None:
        print(f"verify: {done}/{total} contexts checked ({time.perf_counter() - t0:.1f} s)",
              file=sys.stderr, flush=True)

    report = verify_rules(compiled, signature, contexts, max_examples=args.examples,
                          progress=progress)
    print(f"rules: {args.rules}; domain: {args.domain}; {source}")
    print(report.text(domain.action_names))
    return 0 if report.ok else 1
