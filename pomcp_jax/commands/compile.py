"""`pomcp-jax compile RULES --domain D`: print the compiled form of a rule file."""

from __future__ import annotations

from pomcp_jax.commands._common import (
    add_domain_arguments,
    add_rules_arguments,
    consts_from_args,
    domain_from_args,
)
from pomcp_jax.commands.verify import warn_if_empty

HELP = "compile an ASP rule file against a domain and print the array program it became"


def add_arguments(parser) -> None:
    parser.add_argument("rules", help="the .lp rule file")
    add_domain_arguments(parser)
    add_rules_arguments(parser, verify=False)


def main(args) -> int:
    from pomcp_jax.asp import compile_rules

    domain = domain_from_args(args)
    signature = domain.signature
    if signature is None:
        raise ValueError(f"domain {args.domain!r} has no feature signature (no rules apply)")
    compiled = compile_rules(args.rules, signature, num_actions=domain.num_actions,
                             consts=consts_from_args(args))
    warn_if_empty(compiled, args.rules)
    print(f"# domain {args.domain}: actions "
          + ", ".join(f"{i}:{n}" for i, n in enumerate(domain.action_names)))
    print("# signature: entities " + ", ".join(f"{n}={k}" for n, k in signature.entities)
          + "; features " + ", ".join(
              f"{p.name}({','.join(p.args + ((p.value,) if p.value else ()))})"
              for p in signature.features))
    print(compiled.describe())
    return 0
