"""Analysed rule statements -> plan steps: each body becomes a conjunction of broadcast
array expressions over the axes of its entity variables (see `compile`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from pomcp_jax.asp import expr as E
from pomcp_jax.asp import host
from pomcp_jax.asp.analysis import Analysis, Pred
from pomcp_jax.asp.parse import (
    Arith,
    Atom,
    AtomLit,
    Choice,
    Compare,
    Constraint,
    Interval,
    Loc,
    Neg,
    Num,
    Rule,
    Var,
    Weak,
    fail,
    term_vars,
)
from pomcp_jax.asp.plan import (
    ChoiceStep,
    CompiledRules,
    CostStep,
    Key,
    RuleStep,
    UnsatStep,
)


class Compiler(Analysis):
    """A program and a signature -> `CompiledRules` (`build`)."""

    def build(self) -> CompiledRules:
        for name, arity, loc in self.program.show_terms:
            if name in self.action_atoms:
                raise fail(loc, f"#show of the term {name}/{arity} with a condition is not "
                                f"supported for action atoms (write a rule {name} :- "
                                f"condition. and #show {name}/{arity}.)")
        self.classify()
        self.infer_types()
        order = self.order()
        self.dependence(order)
        steps: list[Any] = []
        choice_steps = {id(c): self.compile_choice(c) for c in self.program.choices}
        for node in order:
            if isinstance(node, Choice):
                steps.append(choice_steps[id(node)])
            else:
                for rule in self.rules_of(node):
                    steps.append(self.compile_rule(rule))
        unsat = tuple(self.compile_unsat(c) for c in self.program.constraints
                      if not self.chosen_literals(c.body))
        tables = tuple((k, tuple(self.entities[t] for t in p.types))
                       for k, p in self.preds.items() if p.kind in ("derived", "chosen"))
        actions = tuple((k, self.action_atoms[k[0]].action, self.action_atoms[k[0]].offset_arg)
                        for k, p in self.preds.items()
                        if p.kind in ("derived", "chosen") and k[0] in self.action_atoms
                        and self.program.shown(k))
        return CompiledRules(self.sig, self.program, self.num_actions, tables, tuple(steps),
                             unsat, actions, tuple(self.declared.items()))

    def compile_rule(self, rule: Rule) -> RuleStep:
        clause = _Clause(self, rule.body, rule.loc)
        head = clause.head_index(rule.head, self.preds[rule.head.key])
        return RuleStep(rule.head.key, clause.frame, clause.expr(), head, rule.loc)

    def compile_unsat(self, con: Constraint) -> UnsatStep:
        clause = _Clause(self, con.body, con.loc)
        return UnsatStep(clause.frame, clause.expr(), con.loc)

    def compile_choice(self, choice: Choice) -> ChoiceStep:
        choice = _unbounded_choice_locally(choice)
        keys: list[Key] = []
        for element in choice.elements:
            if element.atom.key not in keys:
                keys.append(element.atom.key)
        body_vars = {v.name for l in choice.body for v in _lit_vars(l) if not v.anonymous}
        candidates = []
        for element in choice.elements:
            shared = body_vars & {v.name for l in (AtomLit(element.atom),) + element.condition
                                  for v in _lit_vars(l)}
            if shared:
                raise fail(choice.loc, f"variable {min(shared)} is shared between the "
                                       "choice rule's body and its elements; not supported")
            clause = _Clause(self, element.condition, choice.loc)
            head = clause.head_index(element.atom, self.preds[element.atom.key])
            candidates.append(RuleStep(element.atom.key, clause.frame, clause.expr(), head,
                                       choice.loc))
        forbidden, costs = [], []
        for con in self.program.constraints:
            chosen = self.chosen_literals(con.body)
            if chosen and chosen[0].atom.key in keys:
                clause = _Clause(self, con.body, con.loc, skip=chosen[0])
                head = clause.head_index(chosen[0].atom, self.preds[chosen[0].atom.key])
                forbidden.append(RuleStep(chosen[0].atom.key, clause.frame, clause.expr(),
                                          head, con.loc))
        for weak in self.program.weaks:
            chosen = self.chosen_literals(weak.body)
            if chosen and chosen[0].atom.key in keys:
                costs.append(self.compile_cost(weak, chosen[0]))
        levels = tuple(sorted({c.level for c in costs}, reverse=True))
        body = None
        if choice.body:
            clause = _Clause(self, choice.body, choice.loc)
            body = (clause.frame, clause.expr())
        lower = choice.lower if choice.lower is not None else 0
        sizes = tuple(tuple(self.entities[t] for t in self.preds[k].types) for k in keys)
        return ChoiceStep(tuple(keys), sizes, tuple(candidates), tuple(forbidden),
                          tuple(costs), levels, body, max(lower, 0), choice.upper, choice.loc)

    def compile_cost(self, weak: Weak, chosen: AtomLit) -> CostStep:
        loc = weak.loc
        atom = chosen.atom
        term_names = {t.name for t in weak.terms if isinstance(t, Var)}
        for arg in atom.args:
            if isinstance(arg, Var) and (arg.anonymous or arg.name not in term_names):
                raise fail(loc, f"weak constraint: variable {arg} of the chosen atom {atom} "
                                "must appear among the terms [w@l, ..., "
                                f"{arg}, ...] (otherwise clingo merges the tuples of distinct "
                                "atoms; not separable)")
        types = self.var_types((), weak.body, loc)
        tuple_entities = {n for n in term_names if types.get(n, ("", ""))[0] == "entity"}
        determined = set(tuple_entities)
        grew = True
        while grew:
            grew = False
            for lit in weak.body:
                if isinstance(lit, AtomLit) and not lit.negated and \
                        lit.atom.name in self.features and \
                        self.features[lit.atom.name].value is not None:
                    ents = [a for a in lit.atom.args[:-1] if isinstance(a, Var)]
                    last = lit.atom.args[-1]
                    if all(a.name in determined for a in ents) and isinstance(last, Var) and \
                            not last.anonymous and last.name not in determined:
                        determined.add(last.name)
                        grew = True
        for what, term in [("weight", weak.weight)] + [("term", t) for t in weak.terms]:
            for var in term_vars(term):
                if var.name not in determined:
                    raise fail(loc, f"weak constraint {what} {term}: variable {var} is not "
                                    "determined by the entity variables among the terms, so "
                                    "clingo's tuple semantics would merge distinct bindings "
                                    "(not separable; add the entity variables it depends on "
                                    "to the terms)")

        def rank(lit):  # bind values from atoms over determined entities first
            if isinstance(lit, AtomLit) and not lit.negated:
                ents = {a.name for a in lit.atom.args if isinstance(a, Var)}
                return 0 if ents <= determined else 1
            return 2

        body = tuple(sorted(weak.body, key=rank))
        clause = _Clause(self, body, loc, skip=chosen)
        head = clause.head_index(atom, self.preds[atom.key])
        weight = clause.term(weak.weight, "weight")
        free = tuple(i for i, n in enumerate(clause.frame.names) if n not in tuple_entities)
        cond = E.Reduce("any", clause.expr(), free)
        return CostStep(atom.key, weak.level, clause.frame, E.Where(cond, weight), head, loc)


def _unbounded_choice_locally(choice: Choice) -> Choice:
    """`{ p(X) : c } :- body(X).` without bounds is `{ p(X) : c, body(X) }.`

    Each ground instance of the body gives its own choice; without bounds any subset of the
    union of their candidates is an answer, which is what the rewritten rule says. With
    bounds the instances constrain separately, so shared variables stay rejected.
    """
    if choice.upper is not None or choice.lower not in (None, 0) or not choice.body:
        return choice
    body_vars = {v.name for lit in choice.body for v in _lit_vars(lit)}
    element_vars = {v.name for e in choice.elements
                    for lit in (AtomLit(e.atom),) + e.condition for v in _lit_vars(lit)}
    if not body_vars & element_vars:
        return choice
    elements = tuple(dataclasses.replace(e, condition=e.condition + choice.body)
                     for e in choice.elements)
    return dataclasses.replace(choice, elements=elements, body=())


def _lit_vars(lit) -> tuple[Var, ...]:
    if isinstance(lit, AtomLit):
        return _atom_vars(lit.atom)
    return term_vars(lit.left) + term_vars(lit.right)


def _atom_vars(atom: Atom) -> tuple[Var, ...]:
    return tuple(v for t in atom.args for v in term_vars(t))


class _Clause:
    """One body: its axes (entity variables), value bindings and the conjunction."""

    def __init__(self, comp: Compiler, body, loc: Loc, skip: AtomLit | None = None):
        self.comp = comp
        self.loc = loc
        self.types = comp.var_types((), body, loc)
        names: list[str] = []
        sizes: list[int] = []
        positive = [l for l in body if isinstance(l, AtomLit) and not l.negated]
        for lit in positive:
            for arg in lit.atom.args:
                if isinstance(arg, Var) and self.types.get(arg.name, ("",))[0] == "entity" \
                        and arg.name not in names:
                    names.append(arg.name)
                    sizes.append(comp.entities[self.types[arg.name][1]])
        self.bound_entities = set(names)
        for lit in body:  # anonymous entity variables of negative literals are local axes
            if isinstance(lit, AtomLit) and lit.negated:
                for arg in lit.atom.args:
                    if isinstance(arg, Var) and arg.anonymous and arg.name in self.types:
                        names.append(arg.name)
                        sizes.append(comp.entities[self.types[arg.name][1]])
        self.frame = E.Frame(tuple(names), tuple(sizes))
        self.values: dict[str, E.Expr] = {}
        self.items: list[E.Expr] = []
        statics = []
        for lit in positive:
            if lit is skip:
                continue
            pred = comp.preds.get(lit.atom.key)
            if pred is not None and pred.kind == "static":
                statics.append(lit)
                continue
            self.items.extend(self.atom(lit.atom, bind=True))
        for lit in body:
            if isinstance(lit, AtomLit) and lit.negated:
                local = tuple(self.frame.names.index(a.name) for a in lit.atom.args
                              if isinstance(a, Var) and a.anonymous and a.name in self.types)
                self.items.append(E.Not(E.Reduce("any", _conj(self.atom(lit.atom, False)),
                                                 local)))
        for lit in statics:
            self.items.append(self.static(lit.atom))
        for lit in body:
            if isinstance(lit, Compare):
                self.items.append(E.Binary(lit.op, self.term(lit.left, f"comparison {lit}"),
                                           self.term(lit.right, f"comparison {lit}")))
        for lit in body:
            if isinstance(lit, AtomLit) and lit.negated:
                for var in _atom_vars(lit.atom):
                    if not var.anonymous:
                        self.require(var, f"negative literal {lit}")

    def expr(self) -> E.Expr:
        return _conj(self.items)

    def require(self, var: Var, where: str) -> None:
        if var.name not in self.bound_entities and var.name not in self.values:
            raise fail(self.loc, f"unsafe variable {var} in {where} (every variable must occur "
                                 "in a positive feature or derived atom of the body)")

    def entity_index(self, arg, dom: str, atom: Atom):
        if isinstance(arg, Var):
            return E.Ax(self.frame.names.index(arg.name))
        if isinstance(arg, Num):
            size = self.comp.entities[dom]
            if not 0 <= arg.value < size:
                raise fail(self.loc, f"{atom}: entity index {arg.value} is out of range for "
                                     f"{dom} (0..{size - 1})")
            return arg.value
        raise fail(self.loc, f"{atom}: term {arg} is not supported as an entity argument "
                             "(use a variable or an integer)")

    def atom(self, atom: Atom, bind: bool) -> list[E.Expr]:
        comp = self.comp
        if atom.name in comp.features:
            pred = comp.features[atom.name]
            ents = atom.args[:len(pred.args)]
            index = tuple(self.entity_index(a, d, atom) for a, d in zip(ents, pred.args))
            gather = E.Gather(atom.name, index)
            # a declared feature's atom must also be a declared grounding (see `host`)
            declared = [E.Gather(host.DECLARED + atom.name, index)] \
                if atom.name in comp.declared else []
            if pred.value is None:
                return declared or [gather]
            value = atom.args[-1]
            if isinstance(value, Var):
                if value.anonymous:
                    return declared
                if value.name not in self.values:
                    if not bind:
                        return [E.Const(False)]  # unreachable: require() reports it
                    self.values[value.name] = gather
                    return declared
                return [E.Binary("=", gather, self.values[value.name])] + declared
            if isinstance(value, Num):
                return [E.Binary("=", gather, E.Const(value.value))] + declared
            raise fail(self.loc, f"{atom}: term {value} is not supported as a value argument "
                                 "(use a variable or an integer)")
        pred = comp.preds[atom.key]
        index = tuple(self.entity_index(a, d, atom) for a, d in zip(atom.args, pred.types))
        return [E.Gather(atom.name, index, table=atom.key)]

    def static(self, atom: Atom) -> E.Expr:
        options = []
        for fact in self.comp.preds[atom.key].facts:
            conds = []
            for arg, val in zip(atom.args, fact):
                if isinstance(arg, Var) and arg.anonymous:
                    continue
                t = self.term(arg, f"{atom}")
                if isinstance(val, Interval):
                    conds += [E.Binary("<=", E.Const(val.lo), t), E.Binary("<=", t,
                                                                           E.Const(val.hi))]
                elif isinstance(val, Num):
                    conds.append(E.Binary("=", t, E.Const(val.value)))
                else:
                    raise fail(self.loc, f"fact {atom.name}({val}) must be ground")
            options.append(_conj(conds))
        return E.Or(tuple(options)) if len(options) != 1 else options[0]

    def term(self, term, where: str) -> E.Expr:
        if isinstance(term, Num):
            return E.Const(term.value)
        if isinstance(term, Var):
            if term.anonymous:
                raise fail(self.loc, f"anonymous variable in {where} is not supported")
            if term.name in self.values:
                return self.values[term.name]
            if term.name in self.bound_entities:
                return E.Iota(self.frame.names.index(term.name))
            raise fail(self.loc, f"unsafe variable {term} in {where} (variables must be bound "
                                 "by a positive feature or derived atom; assignments are not "
                                 "supported)")
        if isinstance(term, Arith):
            return E.Binary(term.op, self.term(term.left, where), self.term(term.right, where))
        if isinstance(term, Neg):
            return E.Negate(self.term(term.arg, where))
        raise fail(self.loc, f"term {term} is not supported in {where}")

    def head_index(self, atom: Atom, pred: Pred) -> tuple[Any, ...]:
        out = []
        for arg, dom in zip(atom.args, pred.types):
            if isinstance(arg, Var):
                self.require(arg, f"head {atom}")
                if arg.name not in self.bound_entities:
                    raise fail(self.loc, f"{atom}: head argument {arg} is a value; derived and "
                                         "action atoms take entity arguments only")
            out.append(self.entity_index(arg, dom, atom))
        return tuple(out)


def _conj(items) -> E.Expr:
    items = tuple(items)
    return items[0] if len(items) == 1 else E.And(items)
