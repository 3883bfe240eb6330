"""Rules -> a pure array function `mask(features) -> bool[..., A]`, exactly equal to clingo.

Semantics (docs/domains.md): the suggested actions are the shown action atoms that are
brave consequences of the optimal answer sets of rules + the context (`--opt-mode=optN
--enum-mode=brave`), the context set as a host sets it (`host`): a feature the file declares
`#external` for is true only in its declared groundings (a gathered `guess[R]` also needs
`declared:guess[R]`), other features are facts; only `#show`n action atoms reach the mask (no
`#show`: all). The compiler accepts the programs for which it can *prove* that an array
program computes exactly that, and rejects everything else with an `AspError` naming the file,
the line and the construct:

* Normal rules over feature atoms, derived atoms (any name), static facts (`rock(0..3).`),
  `not` of those, comparisons with + - * arithmetic, existential and anonymous variables.
  A functional feature `guess(R,V)` binds `V = guess[R]` (a gather); a second occurrence of a
  bound variable is an equality test; variables not in the head are reduced with `any`.
  Derived predicates are boolean tables over entity arguments, evaluated in dependency order;
  recursion and negative cycles are rejected.
* Choice rules `L { p(X) : cond ; ... } U :- body.` whose body shares no variable with the
  elements, and weak constraints that are *separable*: each mentions exactly one chosen atom
  (positively), its other literals do not depend on choices, its level is an integer, its terms
  contain the chosen atom's variables, and its weight and terms are determined by the entity
  variables among its terms (so distinct bindings give distinct tuples and equal tuples come
  from one binding -- clingo counts identical tuples once, and that is then exact). Weak
  constraints that could produce the same `[w@l, terms]` tuple for different atoms are
  rejected (clingo would count it once). The optimum over `S subset of candidates`,
  `L <= |S| <= U` of a lexicographic additive cost is then a threshold: with `kmax` the
  largest optimal size, atom a is in some optimal S iff fewer than `kmax` candidates are
  strictly cheaper than a (see `select.py`). An unsatisfiable program suggests nothing.
* Integrity constraints over context atoms (unsat when violated) or with one chosen atom
  (that candidate is forbidden).
* Rules that depend on chosen atoms must be linear and monotone: at most one positive literal
  of a choice-dependent predicate per body, no negation of one. Then the brave consequences are
  the least model of the rules with every brave chosen atom true, which is what is computed.
"""

from __future__ import annotations

import os

from pomcp_jax.asp.codegen import Compiler
from pomcp_jax.asp.parse import (
    Program,
    parse_program,
)
from pomcp_jax.asp.plan import CompiledRules, describe
from pomcp_jax.domain import Signature

__all__ = ["CompiledRules", "compile_rules", "describe"]


def compile_rules(program: str | os.PathLike | Program, signature: Signature,
                  num_actions: int | None = None, consts: dict[str, int] | None = None
                  ) -> CompiledRules:
    """Compile a rule file (path, text or parsed Program) against a domain signature.

    `num_actions` defaults to the largest action index the signature's action atoms reach;
    `consts` are clingo's `-c NAME=VALUE` (they override the file's `#const`). Raises
    `AspError` (a ValueError) for anything outside the supported fragment.
    """
    return Compiler(parse_program(program, consts), signature, num_actions).build()
