"""Rules -> a pure array function `mask(features) -> bool[..., A]`, exactly equal to clingo.

Semantics (fixed by DESIGN.md): the suggested actions are the action atoms that are brave
consequences of the optimal answer sets of rules + context facts (`--opt-mode=optN
--enum-mode=brave`). The compiler accepts the programs for which it can *prove* that an array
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

import dataclasses
import itertools
import math
import os
from typing import Any

import jax.numpy as jnp
import numpy as np

from pomcp_jax.asp import expr as E
from pomcp_jax.asp import host, select, unrolled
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
    Program,
    Rule,
    Var,
    Weak,
    fail,
    parse_program,
    term_vars,
)
from pomcp_jax.domain import Signature

Key = tuple[str, int]


def _sig(key: Key) -> str:
    return f"{key[0]}/{key[1]}"


# ---- the compiled plan -------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RuleStep:
    """`table[key] |= place(body)`: one normal rule (or one choice element's candidates)."""

    key: Key
    frame: E.Frame
    body: E.Expr
    head: tuple[Any, ...]  # E.Ax | int per head argument
    loc: Loc


@dataclasses.dataclass(frozen=True)
class CostStep:
    """The cost at one level of choosing each atom of `key`: `place(where(body, weight))`."""

    key: Key
    level: int
    frame: E.Frame
    body: E.Expr  # Where(...) over the frame
    head: tuple[Any, ...]
    loc: Loc


@dataclasses.dataclass(frozen=True)
class ChoiceStep:
    """One choice rule: candidates, forbidden atoms, costs and bounds -> brave chosen tables."""

    keys: tuple[Key, ...]
    sizes: tuple[tuple[int, ...], ...]
    candidates: tuple[RuleStep, ...]
    forbidden: tuple[RuleStep, ...]
    costs: tuple[CostStep, ...]
    levels: tuple[int, ...]  # highest priority first
    body: tuple[E.Frame, E.Expr] | None
    lower: int
    upper: int | None
    loc: Loc


@dataclasses.dataclass(frozen=True)
class UnsatStep:
    """A context-only integrity constraint: when its body holds, there is no answer set."""

    frame: E.Frame
    body: E.Expr
    loc: Loc


@dataclasses.dataclass(frozen=True)
class CompiledRules:
    """A rule program compiled against a domain signature.

    `mask` and `derived` are pure functions of the feature arrays (jittable, vmappable); with
    leading batch axes on the features (`guess: int32[..., M]`) they return `bool[..., A]`
    and `bool[..., dims]`. `xp=numpy` evaluates the same plan without JAX (fast for
    verification on many contexts).
    """

    signature: Signature
    program: Program
    num_actions: int
    tables: tuple[tuple[Key, tuple[int, ...]], ...]
    steps: tuple[Any, ...]  # RuleStep | ChoiceStep, in evaluation order
    unsat: tuple[UnsatStep, ...]
    actions: tuple[tuple[Key, int, bool], ...]  # (key, action index, offset_arg)
    # declared #external groundings per feature (see `host`); absent: every atom can be true
    declared: tuple[tuple[str, np.ndarray], ...] = ()

    @property
    def suggests_nothing(self) -> bool:
        """No shown action atom is ever derived: the mask is all False in every context."""
        return not self.actions

    def mask(self, features, xp=jnp):
        """Suggested actions: `bool[..., A]` for features with leading batch axes `...`.

        With jax.numpy and one context (no batch axes, as inside a search, vmapped or not),
        the plan is traced element by element (`unrolled`), which XLA fuses into a few
        kernels instead of one per reduction.
        """
        if xp is jnp and not _batch_shape(self.signature, features):
            return unrolled.to_jax(self.evaluate(features, unrolled)[0], bool)
        return self.evaluate(features, xp)[0]

    def derived(self, features, xp=jnp) -> dict[str, Any]:
        """Brave derived/chosen/action atoms as tables `bool[..., dims]` (for explanations)."""
        return self.evaluate(features, xp)[1]

    def fired(self, features) -> list[tuple[Loc, str, list[tuple[int, ...]]]]:
        """For one unbatched context (numpy): every rule that derived something.

        Returns `(location, head predicate, [entity index tuples derived])` per firing rule,
        in evaluation order (rules after a choice see the brave chosen atoms).
        """
        record: list = []
        self.evaluate({k: np.asarray(v)[None] for k, v in features.items()}, np, record)
        out = []
        for step, placed in record:
            hits = [tuple(int(i) for i in idx) for idx in np.argwhere(np.asarray(placed)[0])]
            if hits:
                out.append((step.loc, step.key[0], hits))
        return out

    def evaluate(self, features, xp=jnp, record: list | None = None):
        """`(mask bool[..., A], {predicate: bool[..., dims]})` in one pass.

        With `record` (a list), each normal rule's own derivations are appended to it as
        `(RuleStep, bool[batch, dims])` (for explanations).
        """
        batch_shape, flat = _flatten(self.signature, features, xp)
        for name, table in self.declared:
            flat[host.DECLARED + name] = _declared(self.signature.feature(name),
                                                   self.signature, flat[name], table, xp)
        env = E.Env(xp, flat, {}, math.prod(batch_shape))
        sizes = dict(self.tables)
        for key, shape in self.tables:
            env.tables[key] = xp.zeros((env.batch,) + shape, dtype=bool)
        unsat = xp.zeros((env.batch,), dtype=bool)
        for step in self.steps:
            if isinstance(step, RuleStep):
                placed = _run_rule(env, step, sizes)
                env.tables[step.key] = xp.logical_or(env.tables[step.key], placed)
                if record is not None:
                    record.append((step, placed))
            else:
                chosen, infeasible = select.run_choice(env, step, sizes)
                env.tables.update(chosen)
                unsat = xp.logical_or(unsat, infeasible)
        for step in self.unsat:
            hit = E.place(env, step.frame, step.body.eval(env, step.frame), (), (), "any")
            unsat = xp.logical_or(unsat, hit)
        ok = xp.logical_not(unsat)
        columns: list[list[Any]] = [[] for _ in range(self.num_actions)]
        for key, action, offset in self.actions:
            table = env.tables[key]
            if offset:
                per = xp.any(table, axis=tuple(range(2, table.ndim))) if table.ndim > 2 else table
                for i in range(per.shape[1]):
                    columns[action + i].append(per[:, i])
            else:
                columns[action].append(xp.any(xp.reshape(table, (env.batch, -1)), axis=1)
                                       if table.ndim > 1 else table)
        false = xp.zeros((env.batch,), dtype=bool)
        cols = [_any_of(xp, c, false) for c in columns]
        mask = xp.logical_and(xp.stack(cols, axis=1), ok[:, None])
        names = _table_names([k for k, _ in self.tables])
        derived = {names[k]: xp.reshape(xp.logical_and(
            env.tables[k], xp.reshape(ok, (env.batch,) + (1,) * len(shape))),
            batch_shape + shape) for k, shape in self.tables}
        return xp.reshape(mask, batch_shape + (self.num_actions,)), derived

    def describe(self) -> str:
        """The compiled form, one block per rule: which array expression each rule became."""
        return describe(self)


def _any_of(xp, items, false):
    out = false
    for item in items:
        out = xp.logical_or(out, item)
    return out


def _table_names(keys: list[Key]) -> dict[Key, str]:
    count: dict[str, int] = {}
    for name, _ in keys:
        count[name] = count.get(name, 0) + 1
    return {k: k[0] if count[k[0]] == 1 else _sig(k) for k in keys}


def _batch_shape(signature: Signature, features) -> tuple[int, ...]:
    """The leading axes of the features beyond their entity arguments (taken from the first)."""
    for pred in signature.features:
        if pred.name in features:
            shape = np.shape(features[pred.name])
            return tuple(shape[:len(shape) - len(pred.args)])
    return ()


def _flatten(signature: Signature, features, xp):
    batch_shape = _batch_shape(signature, features)
    flat = {}
    for pred in signature.features:
        if pred.name in features:
            arr = xp.asarray(features[pred.name])
            flat[pred.name] = xp.reshape(arr, (math.prod(batch_shape),) + tuple(
                arr.shape[len(batch_shape):]))
    return batch_shape, flat


def _declared(pred, signature: Signature, arr, table: np.ndarray, xp):
    """`bool[B, dims]`: whether the context atom of each entity tuple is a declared external.

    A boolean feature's atom is true when the feature is and the grounding is declared; a
    functional one's `guess(L, guess[L])` when that value's grounding is declared.
    """
    if pred.value is None:
        return xp.logical_and(arr, xp.asarray(table[None]))
    out = xp.zeros(np.shape(arr), dtype=bool)
    for k, value in enumerate(signature.value_range(pred.value)):
        column = table[..., k]
        if column.any():
            out = xp.logical_or(out, xp.logical_and(xp.equal(arr, value),
                                                    xp.asarray(column[None])))
    return out


def _run_rule(env: E.Env, step: RuleStep, sizes):
    return E.place(env, step.frame, step.body.eval(env, step.frame), step.head,
                   sizes[step.key], "any")


# ---- the compiler ------------------------------------------------------------------------


def compile_rules(program: str | os.PathLike | Program, signature: Signature,
                  num_actions: int | None = None, consts: dict[str, int] | None = None
                  ) -> CompiledRules:
    """Compile a rule file (path, text or parsed Program) against a domain signature.

    `num_actions` defaults to the largest action index the signature's action atoms reach;
    `consts` are clingo's `-c NAME=VALUE` (they override the file's `#const`). Raises
    `AspError` (a ValueError) for anything outside the supported fragment.
    """
    return _Compiler(parse_program(program, consts), signature, num_actions).build()


@dataclasses.dataclass
class _Pred:
    kind: str  # feature | derived | chosen | static
    types: list[str | None]  # entity domain of each argument (derived/chosen)
    facts: list[tuple[Any, ...]] = dataclasses.field(default_factory=list)  # static
    owner: Any = None  # the Choice of a chosen predicate


class _Compiler:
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
        self.preds: dict[Key, _Pred] = {}
        self._by_head: dict[Key, list[Rule]] | None = None

    # -- predicates and their types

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
                self.preds[key] = _Pred("static", [None] * key[1], [r.head.args for r in rules])
        for key in heads:
            if key not in self.preds:
                self.preds[key] = _Pred("derived", [None] * key[1])
        for choice in prog.choices:
            for element in choice.elements:
                key = element.atom.key
                self.check_not_feature(element.atom, choice.loc)
                known = self.preds.get(key)
                if known is not None and known.kind != "chosen":
                    raise fail(choice.loc, f"{_sig(key)} is both chosen and defined by rules "
                                           f"(line {heads[key].line}); not supported")
                if known is not None and known.owner is not choice:
                    raise fail(choice.loc, f"{_sig(key)} is chosen by two choice rules; "
                                           "not supported")
                self.preds[key] = _Pred("chosen", [None] * key[1], owner=choice)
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

    def seed_types(self, key: Key, pred: _Pred, derived_decl) -> None:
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
            pred = _Pred("derived", [None] * len(atom.args))  # never derived: always false
            self.seed_types(atom.key, pred, {(p.name, len(p.args)): p for p in self.sig.derived})
            self.preds[atom.key] = pred
            return
        raise fail(loc, f"unknown predicate {_sig(atom.key)} in {atom} (not a feature of the "
                        "domain, an action, or defined by a rule)")

    def clauses(self):
        """(head atoms, body literals, loc) of every statement, for typing and checks."""
        for rule in self.program.rules:
            if rule.body or self.preds.get(rule.head.key, _Pred("x", [])).kind != "static":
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
                                    f"{_sig(atom.key)} (use it with a variable bound by a "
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
                name = _sig(node) if isinstance(node, tuple) else "a chosen atom"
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
                and self.preds.get(l.atom.key, _Pred("x", [])).kind in ("derived", "chosen")]

    def chosen_literals(self, body) -> list[AtomLit]:
        return [l for l in body if isinstance(l, AtomLit)
                and self.preds.get(l.atom.key, _Pred("x", [])).kind == "chosen"]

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

    def __init__(self, comp: _Compiler, body, loc: Loc, skip: AtomLit | None = None):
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

    def head_index(self, atom: Atom, pred: _Pred) -> tuple[Any, ...]:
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


# ---- describe ----------------------------------------------------------------------------


def _head_text(key: Key, head, frame: E.Frame) -> str:
    if not head:
        return key[0]
    parts = [str(h) if isinstance(h, int) else frame.names[h.axis] for h in head]
    return f"{key[0]}[{','.join(parts)}]"


def describe(rules: CompiledRules) -> str:
    """Readable text of the compiled plan (the array expression of every rule)."""
    sig = rules.signature
    lines = [f"# compiled {rules.program.file} for entities "
             + ", ".join(f"{n}={k}" for n, k in sig.entities)
             + f"; {rules.num_actions} actions"]
    lines.append("# tables: " + ", ".join(f"{_sig(k)}{list(s)}" for k, s in rules.tables))
    for step in rules.steps:
        if isinstance(step, RuleStep):
            lines.append(f"{step.loc}: {_head_text(step.key, step.head, step.frame)} |= "
                         f"{_reduce_text(step.frame, step.head, step.body)}")
        else:
            lines.extend(select.describe_choice(step, _head_text, _reduce_text))
    for step in rules.unsat:
        lines.append(f"{step.loc}: UNSAT |= {_reduce_text(step.frame, (), step.body)}")
    for key, action, offset in rules.actions:
        target = f"mask[{action}+{key[0]}]" if offset else f"mask[{action}]"
        lines.append(f"# {target} |= any({_sig(key)})")
    return "\n".join(lines)


def _reduce_text(frame: E.Frame, head, body: E.Expr, kind: str = "any") -> str:
    axes = tuple(i for i in range(frame.rank)
                 if i not in {h.axis for h in head if isinstance(h, E.Ax)})
    return E.Reduce(kind, body, axes).render(frame)

