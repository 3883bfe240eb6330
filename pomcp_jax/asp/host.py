"""The host conventions that are part of a rule file's meaning (docs/domains.md).

A planner that calls clingo grounds the file once and sets each context with
`assign_external`; it reads the suggested actions from clingo's output. Two things follow,
and both the compiler and the verifier take them from here:

* Declared externals. Where the file declares `#external guess(L,V) : level(L), prob(V).`,
  only those groundings can ever be true: an undeclared `guess(3,100)` cannot be made true
  by the host (it is not in the ground program), so in the context it is simply false. A
  feature the file declares nothing for is read as facts (every context atom true), which
  is what a host adding the context as facts sees.
* `#show`. Only shown action atoms are read (no `#show`: every atom, as clingo).

The declared groundings are clingo's own: the file is grounded once without a context and
`symbolic_atoms` lists the atoms with `is_external`, so conditions, pools, intervals and
constants mean exactly what clingo makes of them.
"""

from __future__ import annotations

import itertools

import clingo
import numpy as np

from pomcp_jax.asp.parse import Program
from pomcp_jax.domain import Signature

DECLARED = "declared:"  # prefix of the feature-array name of a feature's declared atoms
Declared = dict[str, np.ndarray]  # feature -> bool[entity dims..., values] | bool[entity dims]


def control(program: Program, options: tuple[str, ...] = ()) -> clingo.Control:
    """A Control holding the program (with its `-c` constants), not yet grounded."""
    messages: list[str] = []
    ctl = clingo.Control(["--warn=none", *options, *program.clingo_args],
                         logger=lambda _code, message: messages.append(message),
                         message_limit=1)
    try:
        ctl.add("base", [], program.text)
    except RuntimeError:
        detail = messages[0].strip().splitlines()[0] if messages else "clingo cannot parse it"
        raise ValueError(f"{program.file}: {detail}") from None
    return ctl


def declared_features(program: Program) -> set[str]:
    """The features the file declares `#external` for (the others are read as facts)."""
    return {ext.atom.name for ext in program.externals}


def declared_atoms(ctl: clingo.Control, program: Program, signature: Signature) -> Declared:
    """From a grounded Control: which groundings of each declared feature are external.

    Functional features `guess(L,V)` give `bool[entity dims..., len(values)]` (value by
    position in the signature's range), boolean ones `bool[entity dims]`. Groundings outside
    the signature's entity or value ranges can never be a context atom and are dropped.
    """
    sizes = dict(signature.entities)
    values = dict(signature.values)
    out: Declared = {}
    features = {p.name for p in signature.features}
    for name in sorted(declared_features(program) & features):
        pred = signature.feature(name)
        shape = tuple(sizes[d] for d in pred.args)
        vals = list(values[pred.value]) if pred.value is not None else None
        table = np.zeros(shape + ((len(vals),) if vals is not None else ()), bool)
        for atom in ctl.symbolic_atoms.by_signature(name, pred.arity):
            if not atom.is_external:
                continue
            args = atom.symbol.arguments
            if any(a.type != clingo.SymbolType.Number for a in args):
                continue
            index = [a.number for a in args]
            if not all(0 <= i < n for i, n in zip(index, shape)):
                continue
            if vals is not None:
                if index[-1] not in vals:
                    continue
                index[-1] = vals.index(index[-1])
            table[tuple(index)] = True
        out[name] = table
    return out


def undeclared(declared: Declared, signature: Signature, features) -> list[str]:
    """The context atoms of one unbatched context that the file's `#external`s do not
    declare (false for the rules), as ASP text; for explanations."""
    sizes = dict(signature.entities)
    out = []
    for name, table in declared.items():
        pred = signature.feature(name)
        arr = np.asarray(features[name])
        for index in itertools.product(*(range(sizes[d]) for d in pred.args)):
            args = list(index)
            if pred.value is None:
                if not arr[index] or table[index]:
                    continue
            else:
                value = int(arr[index])
                if table[index + (signature.value_range(pred.value).index(value),)]:
                    continue
                args.append(value)
            out.append(f"{name}({','.join(map(str, args))})" if args else name)
    return out


def declared_externals(program: Program, signature: Signature) -> Declared:
    """`declared_atoms` of a grounding without context, grounded as `ClingoEngine` grounds
    it (the undeclared features as externals), so that a declaration whose condition reads
    another feature means the same to both (nothing when none is declared)."""
    if not program.externals:
        return {}
    ctl = control(program)
    ctl.add("base", [], external_declarations(program, signature))
    ctl.ground([("base", [])])
    return declared_atoms(ctl, program, signature)


def external_declarations(program: Program, signature: Signature) -> str:
    """`#external` for every possible context atom of the features the file uses without
    declaring them (the facts reading, as externals so that one grounding serves all)."""
    sizes = dict(signature.entities)
    values = dict(signature.values)
    used = program_predicates(program)
    own = declared_features(program)
    decls = []
    for pred in signature.features:
        if pred.name not in used or pred.name in own:
            continue
        vals = values[pred.value] if pred.value is not None else (None,)
        for index in itertools.product(*(range(sizes[d]) for d in pred.args)):
            for v in vals:
                args = list(map(str, index)) + ([str(v)] if v is not None else [])
                decls.append(f"#external {pred.name}({','.join(args)})." if args
                             else f"#external {pred.name}.")
    return "\n".join(decls)


def program_predicates(program: Program) -> set[str]:
    """Names of the predicates the program's statements read or write."""
    names = set()
    for statement in (program.rules + program.constraints + program.choices + program.weaks
                      + program.externals):
        for field in ("head", "atom"):
            atom = getattr(statement, field, None)
            if atom is not None:
                names.add(atom.name)
        bodies = [getattr(statement, "body", ()), getattr(statement, "condition", ())]
        bodies += [e.condition for e in getattr(statement, "elements", ())]
        names.update(e.atom.name for e in getattr(statement, "elements", ()))
        for body in bodies:
            names.update(lit.atom.name for lit in body if hasattr(lit, "atom"))
    return names


def suggested_from_atoms(atoms, signature: Signature) -> set[int]:
    """Action indices suggested by a set of atoms (any grounding of an action predicate)."""
    actions = {a.name: a for a in signature.actions}
    out = set()
    for sym in atoms or ():
        atom = actions.get(sym.name)
        if atom is None:
            continue
        if atom.offset_arg:
            arg = sym.arguments[0] if sym.arguments else None
            if arg is not None and arg.type == clingo.SymbolType.Number:
                out.add(atom.action + arg.number)
        else:
            out.add(atom.action)
    return out


class ShownAtoms:
    """A ground-program observer: the atoms and terms clingo will output (`#show`).

    `atoms` are `(symbol, program literal)` with literal 0 for facts; `terms` are
    `(symbol, condition literals)` of `#show t : body.`
    """

    def __init__(self):
        self.atoms: list[tuple[clingo.Symbol, int]] = []
        self.terms: list[tuple[clingo.Symbol, list[int]]] = []

    def output_atom(self, symbol: clingo.Symbol, atom: int) -> None:
        self.atoms.append((symbol, atom))

    def output_term(self, symbol: clingo.Symbol, condition) -> None:
        self.terms.append((symbol, list(condition)))
