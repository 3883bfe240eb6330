"""The reference semantics (clingo) and the check that the compiled mask agrees with it.

`clingo_suggested` is the definition of what a rule file means: the action atoms that are
brave consequences of the optimal answer sets of rules + context facts. `verify_rules` runs
it and the compiled mask over many contexts and reports every disagreement with the context
that shows it; zero disagreements is the only passing result.
"""

from __future__ import annotations

import dataclasses
import itertools
import os

import clingo
import numpy as np

from pomcp_jax.asp.compile import CompiledRules, compile_rules
from pomcp_jax.asp.parse import Program, parse_program
from pomcp_jax.domain import Signature


def context_facts(features, signature: Signature) -> str:
    """ASP facts for one unbatched context, e.g. `guess(0,70). sampled(2). at_station.`"""
    sizes = dict(signature.entities)
    out = []
    for pred in signature.features:
        arr = np.asarray(features[pred.name])
        for index in itertools.product(*(range(sizes[d]) for d in pred.args)):
            args = [str(i) for i in index]
            if pred.value is not None:
                args.append(str(int(arr[index])))
            elif not bool(arr[index]):
                continue
            out.append(f"{pred.name}({','.join(args)})." if args else f"{pred.name}.")
    return " ".join(out)


def random_contexts(signature: Signature, n: int, seed: int) -> dict[str, np.ndarray]:
    """`n` contexts drawn uniformly from the signature's ranges (leading axis n, numpy).

    Functional features get a value uniform over their range per entity tuple, boolean ones a
    fair coin. Features are drawn independently (e.g. `min_dist` need not match `dist`): the
    verifier checks the compiler against clingo on any context, consistent or not.
    """
    rng = np.random.default_rng(seed)
    sizes = dict(signature.entities)
    values = dict(signature.values)
    out = {}
    for pred in signature.features:
        shape = (n,) + tuple(sizes[d] for d in pred.args)
        if pred.value is None:
            out[pred.name] = rng.random(shape) < 0.5
        else:
            out[pred.name] = rng.choice(np.asarray(values[pred.value], np.int32), size=shape)
    return out


def clingo_brave(program_text: str, facts: str) -> set[clingo.Symbol] | None:
    """The brave consequences of the optimal answer sets (all atoms), or None when unsat."""
    ctl = clingo.Control(["--opt-mode=optN", "--enum-mode=brave", "--models=0",
                          "--warn=none"])
    ctl.add("base", [], program_text)
    ctl.add("base", [], facts)
    ctl.ground([("base", [])])
    found: list[tuple[bool, list[clingo.Symbol]]] = []

    def on_model(model: clingo.Model) -> None:
        found.append((model.optimality_proven or not model.cost,
                      model.symbols(atoms=True)))

    ctl.solve(on_model=on_model)
    proven = [atoms for ok, atoms in found if ok]
    return set(proven[-1]) if proven else None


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


def clingo_suggested(program_text: str, facts: str, signature: Signature) -> set[int]:
    """Brave-optimal action indices of rules + facts, computed by clingo (a fresh Control)."""
    return suggested_from_atoms(clingo_brave(program_text, facts), signature)


@dataclasses.dataclass(frozen=True)
class Disagreement:
    """One context where the compiled mask and clingo differ."""

    index: int
    facts: str
    compiled: tuple[int, ...]
    clingo: tuple[int, ...]


@dataclasses.dataclass(frozen=True)
class VerifyReport:
    checked: int
    disagreements: int
    examples: tuple[Disagreement, ...]

    @property
    def ok(self) -> bool:
        return self.disagreements == 0

    def text(self, action_names: tuple[str, ...] | None = None) -> str:
        def names(actions):
            if action_names is None:
                return "{" + ", ".join(map(str, actions)) + "}"
            return "{" + ", ".join(f"{a}:{action_names[a]}" if a < len(action_names)
                                   else str(a) for a in actions) + "}"

        lines = [f"contexts checked: {self.checked}", f"disagreements: {self.disagreements}"]
        for d in self.examples:
            lines.append(f"context {d.index}: {d.facts}")
            lines.append(f"  compiled: {names(d.compiled)}")
            lines.append(f"  clingo:   {names(d.clingo)}")
        return "\n".join(lines)


def verify_rules(rules: str | os.PathLike | Program | CompiledRules, signature: Signature,
                 contexts: dict[str, np.ndarray], max_examples: int = 5) -> VerifyReport:
    """Compare the compiled mask with clingo on every context (leading axis of `contexts`)."""
    compiled = rules if isinstance(rules, CompiledRules) else compile_rules(
        parse_program(rules), signature)
    text = compiled.program.text
    mask = np.asarray(compiled.mask(contexts, xp=np))
    examples, bad = [], 0
    for i in range(mask.shape[0]):
        one = {k: v[i] for k, v in contexts.items()}
        facts = context_facts(one, signature)
        want = clingo_suggested(text, facts, signature)
        got = set(np.flatnonzero(mask[i]).tolist())
        if got != want:
            bad += 1
            if len(examples) < max_examples:
                examples.append(Disagreement(i, facts, tuple(sorted(got)), tuple(sorted(want))))
    return VerifyReport(mask.shape[0], bad, tuple(examples))
