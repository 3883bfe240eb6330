"""`pomcp-jax verify RULES --domain D`: compiled mask vs clingo on many contexts.

Exit status 0 only with zero disagreements, 1 with disagreements, 2 for a file outside the
supported fragment (or any other user error).
"""

from __future__ import annotations

import sys
import time

HELP = "check that the compiled rule mask equals clingo's brave-optimal actions"


def add_arguments(parser) -> None:
    from pomcp_jax.commands._common import add_domain_arguments, add_rules_arguments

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
    from pomcp_jax.asp import verify_file
    from pomcp_jax.commands._common import consts_from_args, domain_from_args

    domain = domain_from_args(args)
    t0 = time.perf_counter()

    def compiled(rules) -> None:
        warn_if_empty(rules, args.rules)
        print(f"verify: compiled {args.rules} in {time.perf_counter() - t0:.1f} s; grounding "
              "once, then one solve per context", file=sys.stderr, flush=True)

    def progress(done: int, total: int) -> None:
        print(f"verify: {done}/{total} contexts checked ({time.perf_counter() - t0:.1f} s)",
              file=sys.stderr, flush=True)

    check = verify_file(args.rules, domain, random=args.random, seed=args.seed,
                        traces=args.traces, consts=consts_from_args(args),
                        max_examples=args.examples, on_compiled=compiled, progress=progress)
    print(check.text(domain.action_names))
    return 0 if check.ok else 1
