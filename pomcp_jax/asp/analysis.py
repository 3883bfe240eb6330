"""What a rule program is before it becomes arrays: predicate kinds, entity types,
the evaluation order (stratification) and the checks that keep it inside the
fragment (see `compile`). `Analysis` is the first half of the compiler; `codegen`
turns the analysed statements into plan steps.
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import Any

from pomcp_jax.asp import host
from pomcp_jax.asp.parse import (
    Atom,
    AtomLit,
    Loc,
    Num,
    Program,
    Rule,
    Var,
    Weak,
    fail,
    term_vars,
)
from pomcp_jax.asp.plan import Key, key_text
from pomcp_jax.domain import Signature


@dataclasses.dataclass
class Pred:
    kind: str  # feature | derived | chosen | static
    types: list[str | None]  # entity domain of each argument (derived/chosen)
    facts: list[tuple[Any, ...]] = dataclasses.field(default_factory=list)  # static
    owner: Any = None  # the Choice of a chosen predicate


class Analysis:
    """The analysis half of the compiler (state and checks)."""

    def __init__(self, program: Program, signature: Signature, num_actions: int | None):
        self.program = program
        self.sig = signature
        self.entities = dict(signature.entities)
        self.values = dict(signature.values)
        self.features = {p.name: p for p in signature.features}
        self.action_atoms = {a.name: a for a in signature.actions}
        reach = [a.action + (self.entities[a.args[0]] if a.offset_arg else 1)
                 for a in signature.actions]
        self.num_actions = num_actions if num_actions is not None else max(reach, default=0)
        self.preds: dict[Key, Pred] = {}
        self._by_head: dict[Key, list[Rule]] | None = None

    # -- predicates and their types

    def classify(self) -> None:
        prog = self.program
        derived_decl = {(p.name, len(p.args)): p for p in self.sig.derived}
        heads: dict[Key, Loc] = {}
        nonfact: set[Key] = set()
        fact_rules: dict[Key, list[Rule]] = {}
        for rule in prog.rules:
            key = rule.head.key
            self.check_not_feature(rule.head, rule.loc)
            heads.setdefault(key, rule.loc)
            if rule.body or any(term_vars(t) for t in rule.head.args):
                nonfact.add(key)
            else:
                fact_rules.setdefault(key, []).append(rule)
        for key, rules in fact_rules.items():
            if key not in nonfact and key[0] not in self.action_atoms and \
                    key not in derived_decl:
                self.preds[key] = Pred("static", [None] * key[1], [r.head.args for r in rules])
        for key in heads:
            if key not in self.preds:
                self.preds[key] = Pred("derived", [None] * key[1])
        for choice in prog.choices:
            for element in choice.elements:
                key = element.atom.key
                self.check_not_feature(element.atom, choice.loc)
                known = self.preds.get(key)
                if known is not None and known.kind != "chosen":
                    raise fail(choice.loc, f"{key_text(key)} is both chosen and defined by rules "
                                           f"(line {heads[key].line}); not supported")
                if known is not None and known.owner is not choice:
                    raise fail(choice.loc, f"{key_text(key)} is chosen by two choice rules; "
                                           "not supported")
                self.preds[key] = Pred("chosen", [None] * key[1], owner=choice)
        for key, pred in self.preds.items():
            if pred.kind in ("derived", "chosen"):
                self.seed_types(key, pred, derived_decl)
        for ext in prog.externals:
            atom = ext.atom
            if atom.name not in self.features:
                raise fail(ext.loc, f"#external {atom}: {atom.name} is not a feature of the "
                                    "domain (externals declare context atoms)")
            self.check_feature_arity(atom, ext.loc)
        self.declared = host.declared_externals(prog, self.sig)
        for statement in self.clauses():
            for lit in statement[1]:
                if isinstance(lit, AtomLit):
                    self.check_body_atom(lit.atom, statement[2])

    def seed_types(self, key: Key, pred: Pred, derived_decl) -> None:
        decl = derived_decl.get(key)
        if decl is not None:
            pred.types = list(decl.args)
        action = self.action_atoms.get(key[0])
        if action is not None:
            if action.offset_arg and key[1] == 0:
                raise fail(self.first_loc(key), f"action atom {key[0]} needs its "
                           f"{action.args[0]} argument (it suggests action {action.action}+"
                           "argument)")
            for i, dom in enumerate(action.args[:key[1]]):
                pred.types[i] = dom

    def first_loc(self, key: Key) -> Loc:
        for rule in self.program.rules:
            if rule.head.key == key:
                return rule.loc
        for choice in self.program.choices:
            return choice.loc
        return Loc(self.program.file, 1)

    def check_not_feature(self, atom: Atom, loc: Loc) -> None:
        if atom.name in self.features:
            raise fail(loc, f"feature predicate {atom.name} cannot be defined by the rules "
                            "(features come from the context)")

    def check_feature_arity(self, atom: Atom, loc: Loc) -> None:
        pred = self.features[atom.name]
        if len(atom.args) != pred.arity:
            want = ", ".join(pred.args + ((pred.value,) if pred.value else ()))
            raise fail(loc, f"{atom}: wrong arity for feature {atom.name}/{pred.arity} "
                            f"({want or 'no arguments'})")

    def check_body_atom(self, atom: Atom, loc: Loc) -> None:
        if atom.name in self.features:
            self.check_feature_arity(atom, loc)
            return
        if atom.key in self.preds:
            return
        if atom.name in self.action_atoms or atom.key in {(p.name, len(p.args))
                                                          for p in self.sig.derived}:
            pred = Pred("derived", [None] * len(atom.args))  # never derived: always false
            self.seed_types(atom.key, pred, {(p.name, len(p.args)): p for p in self.sig.derived})
            self.preds[atom.key] = pred
            return
        raise fail(loc, f"unknown predicate {key_text(atom.key)} in {atom} (not a feature of the "
                        "domain, an action, or defined by a rule)")

    def clauses(self):
        """(head atoms, body literals, loc) of every statement, for typing and checks."""
        for rule in self.program.rules:
            if rule.body or self.preds.get(rule.head.key, Pred("x", [])).kind != "static":
                yield (rule.head,), rule.body, rule.loc
        for choice in self.program.choices:
            yield (), choice.body, choice.loc
            for element in choice.elements:
                yield (element.atom,), element.condition, choice.loc
        for weak in self.program.weaks:
            yield (), weak.body, weak.loc
        for con in self.program.constraints:
            yield (), con.body, con.loc

    def infer_types(self) -> None:
        changed = True
        while changed:
            changed = False
            for heads, body, loc in self.clauses():
                types = self.var_types(heads, body, loc)
                for atom in heads + tuple(l.atom for l in body if isinstance(l, AtomLit)):
                    pred = self.preds.get(atom.key)
                    if pred is None or pred.kind not in ("derived", "chosen"):
                        continue
                    for i, arg in enumerate(atom.args):
                        if isinstance(arg, Var) and arg.name in types:
                            kind, dom = types[arg.name]
                            if kind == "value":
                                raise fail(loc, f"{atom}: argument {arg} is a value "
                                                f"({dom}); derived and action atoms take "
                                                "entity arguments only")
                            if pred.types[i] is None:
                                pred.types[i] = dom
                                changed = True
        if len(self.entities) == 1:  # arguments only ever constant: the one entity domain
            (only,) = self.entities
            for pred in self.preds.values():
                if pred.kind in ("derived", "chosen"):
                    pred.types = [only if t is None else t for t in pred.types]
        for heads, body, loc in self.clauses():
            for atom in heads + tuple(l.atom for l in body if isinstance(l, AtomLit)):
                pred = self.preds.get(atom.key)
                if pred is not None and pred.kind in ("derived", "chosen") and \
                        None in pred.types:
                    i = pred.types.index(None)
                    raise fail(loc, f"cannot infer the entity domain of argument {i + 1} of "
                                    f"{key_text(atom.key)} (use it with a variable bound by a "
                                    "feature atom)")

    def var_types(self, heads, body, loc) -> dict[str, tuple[str, str]]:
        """Variable -> ("entity", domain) | ("value", range) from the typed positions."""
        types: dict[str, tuple[str, str]] = {}

        def note(var: Var, kind: str, dom: str, atom: Atom) -> None:
            old = types.get(var.name)
            if old is None:
                types[var.name] = (kind, dom)
            elif old != (kind, dom):
                what = {"entity": "an entity index", "value": "a value"}
                if old[0] != kind:
                    raise fail(loc, f"variable {var} is used both as {what[old[0]]} "
                                    f"({old[1]}) and as {what[kind]} ({dom}) in {atom}")
                if kind == "entity":
                    raise fail(loc, f"variable {var} ranges over {old[1]} and over {dom} "
                                    f"(in {atom})")

        for atom in heads + tuple(l.atom for l in body if isinstance(l, AtomLit)):
            if atom.name in self.features:
                pred = self.features[atom.name]
                for arg, dom in zip(atom.args, pred.args):
                    if isinstance(arg, Var):
                        note(arg, "entity", dom, atom)
                if pred.value is not None and isinstance(atom.args[-1], Var):
                    note(atom.args[-1], "value", pred.value, atom)
                continue
            pred = self.preds.get(atom.key)
            if pred is not None and pred.kind in ("derived", "chosen"):
                for arg, dom in zip(atom.args, pred.types):
                    if isinstance(arg, Var) and dom is not None:
                        note(arg, "entity", dom, atom)
        return types

    # -- dependencies, stratification, choice dependence

    def rules_of(self, key: Key) -> list[Rule]:
        if self.preds[key].kind != "derived":
            return []
        if self._by_head is None:  # one pass: a big file has tens of thousands of rules
            self._by_head = {}
            for rule in self.program.rules:
                self._by_head.setdefault(rule.head.key, []).append(rule)
        return self._by_head.get(key, [])

    def order(self) -> list[Any]:
        """Derived keys and Choice statements in an order where dependencies come first."""
        deps: dict[Any, list[tuple[Any, Loc]]] = {}
        negative: set[tuple[Key, Key]] = set()  # (head, body key) of negative edges
        nodes: list[Any] = []
        for key, pred in self.preds.items():
            if pred.kind == "derived":
                nodes.append(key)
                deps[key] = [(a, r.loc) for r in self.rules_of(key) for a in self.body_keys(r.body)]
                negative.update((key, a) for r in self.rules_of(key)
                                for a in self.body_keys(r.body, negated=True))
            elif pred.kind == "chosen":
                nodes.append(key)
                deps[key] = [(pred.owner, pred.owner.loc)]
        for choice in self.program.choices:
            nodes.append(choice)
            lits = list(choice.body) + [l for e in choice.elements for l in e.condition]
            chosen = {e.atom.key for e in choice.elements}
            for st in list(self.program.weaks) + list(self.program.constraints):
                if any(l.atom.key in chosen for l in self.chosen_literals(st.body)):
                    lits += [l for l in st.body if not (isinstance(l, AtomLit)
                                                        and l.atom.key in chosen)]
            deps[choice] = [(a, choice.loc) for a in self.body_keys(tuple(lits))]
        done: dict[Any, int] = {}
        out: list[Any] = []

        def ident(node):
            return node if isinstance(node, tuple) else ("choice", id(node))

        def visit(node, path):
            state = done.get(ident(node))
            if state == 2:
                return
            if state == 1:
                where = path[-1][1]
                name = key_text(node) if isinstance(node, tuple) else "a chosen atom"
                start = [ident(n) for n, _ in path].index(ident(node))
                cycle = [n for n, _ in path[start:]] + [node]
                if any((a, b) in negative for a, b in itertools.pairwise(cycle)):
                    raise fail(where, f"unstratified negation: {name} depends on itself "
                                      "through 'not' (not supported)")
                raise fail(where, f"recursion through {name} is not supported (rules must be "
                                  "stratified and non-recursive)")
            done[ident(node)] = 1
            for dep, loc in deps.get(node, []):
                visit(dep, path + [(node, loc)])
            done[ident(node)] = 2
            out.append(node)

        for node in nodes:
            visit(node, [(node, Loc(self.program.file, 1))])
        return out

    def body_keys(self, body, negated: bool | None = None) -> list[Key]:
        return [l.atom.key for l in body if isinstance(l, AtomLit)
                and (negated is None or l.negated == negated)
                and self.preds.get(l.atom.key, Pred("x", [])).kind in ("derived", "chosen")]

    def chosen_literals(self, body) -> list[AtomLit]:
        return [l for l in body if isinstance(l, AtomLit)
                and self.preds.get(l.atom.key, Pred("x", [])).kind == "chosen"]

    def dependence(self, order) -> set[Key]:
        """The predicates whose truth depends on choices; checks linearity and monotonicity."""
        dep: set[Key] = {k for k, p in self.preds.items() if p.kind == "chosen"}
        for node in order:
            if not isinstance(node, tuple) or self.preds[node].kind != "derived":
                continue
            for rule in self.rules_of(node):
                lits = [l for l in rule.body if isinstance(l, AtomLit) and l.atom.key in dep]
                for lit in lits:
                    if lit.negated:
                        raise fail(rule.loc, f"'{lit}' negates an atom that depends on a "
                                             "choice; brave consequences are then not "
                                             "compositional (not supported)")
                if len(lits) > 1:
                    raise fail(rule.loc, f"the body uses {len(lits)} atoms that depend on "
                                         f"choices ({', '.join(map(str, lits))}); only one "
                                         "is supported (brave consequences must be linear)")
                if lits:
                    dep.add(node)
        for choice in self.program.choices:
            for lit in list(choice.body) + [l for e in choice.elements for l in e.condition]:
                if isinstance(lit, AtomLit) and lit.atom.key in dep:
                    raise fail(choice.loc, f"choice rule condition '{lit}' depends on a "
                                           "choice; nested choices are not supported")
        for st in list(self.program.weaks) + list(self.program.constraints):
            lits = [l for l in st.body if isinstance(l, AtomLit) and l.atom.key in dep]
            chosen = self.chosen_literals(st.body)
            kind = "weak constraint" if isinstance(st, Weak) else "integrity constraint"
            if len(lits) > 1 or (lits and (lits[0].negated or lits[0] not in chosen)):
                raise fail(st.loc, f"{kind} is not separable: it must mention exactly one "
                                   "chosen atom, positively, and otherwise only atoms that do "
                                   f"not depend on choices (found {', '.join(map(str, lits))})")
        self.check_tuple_collisions()
        return dep

    def check_tuple_collisions(self) -> None:
        weaks = self.program.weaks
        for i, a in enumerate(weaks):
            for b in weaks[i + 1:]:
                if a.level != b.level or len(a.terms) != len(b.terms):
                    continue
                if not (self.chosen_literals(a.body) or self.chosen_literals(b.body)):
                    continue
                if isinstance(a.weight, Num) and isinstance(b.weight, Num) and \
                        a.weight.value != b.weight.value:
                    continue
                if any(isinstance(x, Num) and isinstance(y, Num) and x.value != y.value
                       for x, y in zip(a.terms, b.terms)):
                    continue
                raise fail(b.loc, f"weak constraints at lines {a.loc.line} and {b.loc.line} "
                                  f"may produce the same [w@{a.level}, terms] tuple, which "
                                  "clingo counts once; give them distinct constant terms or "
                                  "levels (not supported)")

    # -- clauses to array expressions
