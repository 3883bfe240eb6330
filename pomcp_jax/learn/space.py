"""The search space S_M: candidate rules from a small mode-bias file.

Bias syntax (one declaration per line; `%` starts a comment):

    maxbody 4                      conditions per rule body (default 3)
    var rock R                     the one body variable: its entity domain and name
    head east exit                 0-ary heads (the variable is existential in the body)
    head sample(R) check(R)        heads over the variable
    bool sampled target            conditions `b(R)` and `not b(R)` (`b`/`not b` if 0-ary)
    posbool min_dist               only `b(R)`
    cmp guess V >= 50..90/10       `guess(R,V), V >= t` for t = 50, 60, ..., 90
    cmp dist D <= 0,1,2            values: a list and/or ranges lo..hi[/step]
    range guess V 70..80/10        `lo <= V <= hi` for every lo < hi of the list
    cmp guess V <= all             every value of the feature's range (signature.values):
                                   `>=` all but the least, `<=` all but the greatest;
    range dist D all               every lo < hi strictly inside the range
    index L <= 0..9                comparisons on the variable itself (`guess(L,V), L <= 4`)
    weak target guess dist         weak-constraint candidates `:~ target(R), f(R,X). [+-X@l]`
    weakcond target min_dist       optional extra condition `b(R)` of those weak constraints

A rule is a head and at most `maxbody` conditions, at most one per *group* (the value of one
feature -- one bound or a range --, one boolean feature, the variable's index), so
`V >= 70, V <= 80` is written as the range `70 <= V <= 80` and never twice. A head never
uses its own predicate in its body. Length (what selection minimises after coverage) is the
number of body literals as written plus one for the head: a feature atom with its
comparison counts 2, a boolean literal 1.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import re

import numpy as np

from pomcp_jax import shipped

OPS = (">=", "<=", "range", "bool", "not", "index>=", "index<=")


@dataclasses.dataclass(frozen=True)
class Condition:
    """One body condition over the variable (or 0-ary).

    op: ">=", "<=", "range" (value of `feature`), "bool"/"not" (boolean `feature`),
    "index>=", "index<=" (the variable itself; feature is None).
    """

    op: str
    feature: str | None
    value: int = 0
    high: int = 0
    var: str = ""

    @property
    def group(self) -> str:
        if self.op.startswith("index"):
            return "index"
        return ("value:" if self.op in (">=", "<=", "range") else "bool:") + self.feature


@dataclasses.dataclass(frozen=True)
class Bias:
    """A parsed bias file (see the module docstring)."""

    maxbody: int
    entity: str | None
    var: str
    heads: tuple[tuple[str, bool], ...]  # (name, takes the variable)
    conditions: tuple[Condition, ...]
    weak: tuple[tuple[str, tuple[str, ...]], ...] = ()
    weakcond: tuple[tuple[str, tuple[str, ...]], ...] = ()
    source: str = "<bias>"


def _values(text: str, where: str) -> list[int]:
    out = []
    for part in text.split(","):
        m = re.fullmatch(r"\s*(-?\d+)\s*(?:\.\.\s*(-?\d+)\s*(?:/\s*(\d+))?)?\s*", part)
        if not m:
            raise ValueError(f"{where}: bad values {text!r} (use 1,2,5 or lo..hi[/step])")
        lo, hi, step = int(m[1]), int(m[2] if m[2] else m[1]), int(m[3] or 1)
        out.extend(range(lo, hi + 1, step))
    return sorted(set(out))


def parse_bias(text: str, signature, source: str = "<bias>", maxbody: int | None = None
               ) -> Bias:
    """Parses bias text against `signature`; errors name the file and line."""
    feats = {p.name: p for p in signature.features}
    feats.update({p.name: p for p in signature.derived})
    heads_known = {a.name: a for a in signature.actions}
    heads_known.update({p.name: p for p in signature.derived})
    body = maxbody
    entity, var = None, "R"
    heads: list[tuple[str, bool]] = []
    conds: list[Condition] = []
    weak, weakcond = {}, {}
    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.split("%")[0].strip()
        if not line:
            continue
        where = f"{source}:{number}"
        word, *rest = line.split()

        def feature(name: str, boolean: bool, where=where, entity=entity) -> str:
            p = feats.get(name)
            if p is None:
                raise ValueError(f"{where}: unknown feature {name!r}")
            if boolean != (getattr(p, "value", None) is None):
                kind = "boolean" if boolean else "functional"
                raise ValueError(f"{where}: {name} is not a {kind} feature")
            if p.args and (entity is None or p.args != (entity,)):
                raise ValueError(f"{where}: {name} ranges over {p.args}, declare `var` first")
            return name

        if word == "maxbody":
            if body is None:
                body = int(rest[0])
        elif word == "var":
            if len(rest) != 2 or rest[0] not in dict(signature.entities):
                raise ValueError(f"{where}: use `var ENTITY NAME` with an entity of "
                                 f"{[e for e, _ in signature.entities]}")
            entity, var = rest
        elif word == "head":
            for h in rest:
                name = h.split("(")[0]
                if name not in heads_known:
                    raise ValueError(f"{where}: unknown head {name!r}")
                heads.append((name, "(" in h))
        elif word in ("bool", "posbool"):
            for name in rest:
                conds.append(Condition("bool", feature(name, True), var=var))
                if word == "bool":
                    conds.append(Condition("not", name, var=var))
        elif word in ("cmp", "range"):
            if word == "cmp" and (len(rest) < 4 or rest[2] not in (">=", "<=")):
                raise ValueError(f"{where}: use `cmp FEATURE VAR >=|<= VALUES`")
            if word == "range" and len(rest) < 3:
                raise ValueError(f"{where}: use `range FEATURE VAR VALUES`")
            name, vname = feature(rest[0], False), rest[1]
            text = "".join(rest[3 if word == "cmp" else 2:])
            if text == "all":  # every value of the feature's range that bounds something
                every = signature.value_range(feats[name].value)
                values = list({">=": every[1:], "<=": every[:-1]}.get(
                    rest[2] if word == "cmp" else "", every[1:-1]))
            else:
                values = _values(text, where)
            if word == "cmp":
                conds += [Condition(rest[2], name, t, var=vname) for t in values]
            else:
                conds += [Condition("range", name, lo, hi, var=vname)
                          for lo, hi in itertools.combinations(values, 2)]
        elif word == "index":
            if entity is None or len(rest) < 2 or rest[0] not in (">=", "<="):
                raise ValueError(f"{where}: use `index >=|<= VALUES` after `var`")
            conds += [Condition("index" + rest[0], None, t, var=var)
                      for t in _values("".join(rest[1:]), where)]
        elif word in ("weak", "weakcond"):
            (weak if word == "weak" else weakcond)[rest[0]] = tuple(rest[1:])
        else:
            raise ValueError(f"{where}: unknown declaration {word!r}")
    if not heads:
        raise ValueError(f"{source}: no `head` declared")
    return Bias(body if body is not None else 3, entity, var, tuple(heads), tuple(conds),
                tuple(weak.items()), tuple(weakcond.items()), source)


def load_bias(path: str | os.PathLike, signature, maxbody: int | None = None) -> Bias:
    path = shipped.find(os.fspath(path))
    if not os.path.exists(path):
        raise ValueError(f"bias file {path} does not exist")
    with open(path) as f:
        return parse_bias(f.read(), signature, path, maxbody)


@dataclasses.dataclass(frozen=True)
class Space:
    """The candidate rules of one head (leading axis R).

    Attributes:
      head: the head predicate; with_var: the head takes the variable as argument.
      conditions: the conditions the rules are made of (axis K).
      body: int32[R, maxbody] condition indices, -1 padded; length: int32[R] (see module).
    """

    head: str
    with_var: bool
    conditions: tuple[Condition, ...]
    body: np.ndarray
    length: np.ndarray

    @property
    def size(self) -> int:
        return int(self.body.shape[0])


def head_conditions(bias: Bias, head: str) -> tuple[Condition, ...]:
    return tuple(c for c in bias.conditions if c.feature != head)


def condition_length(c: Condition) -> int:
    return 2 if c.op in (">=", "<=", "range") else 1


def build_space(bias: Bias, head: str, with_var: bool) -> Space:
    """All rules of `head` within the bias (enumerated: the coverage stage is vectorized)."""
    conds = head_conditions(bias, head)
    groups: dict[str, list[int]] = {}
    for i, c in enumerate(conds):
        groups.setdefault(c.group, []).append(i)
    options = list(groups.values())
    bodies: list[np.ndarray] = [np.full((1, bias.maxbody), -1, np.int32)]
    for k in range(1, bias.maxbody + 1):
        for combo in itertools.combinations(range(len(options)), k):
            grid = np.array(list(itertools.product(*(options[g] for g in combo))), np.int32)
            pad = np.full((len(grid), bias.maxbody - k), -1, np.int32)
            bodies.append(np.concatenate([grid, pad], axis=1))
    body = np.concatenate(bodies)
    lens = np.array([condition_length(c) for c in conds] + [0], np.int32)
    length = 1 + lens[body].sum(1)
    return Space(head, with_var, conds, body, length.astype(np.int32))


def space_size(bias: Bias, head: str) -> int:
    """|S_M| for one head without enumerating it."""
    counts: dict[str, int] = {}
    for c in head_conditions(bias, head):
        counts[c.group] = counts.get(c.group, 0) + 1
    sizes = list(counts.values())
    total = 1
    for k in range(1, bias.maxbody + 1):
        total += sum(math.prod(x) for x in itertools.combinations(sizes, k))
    return total


# ---- rule text ---------------------------------------------------------------------------


def rule_text(space: Space, r: int, bias: Bias, signature, head_name: str | None = None
              ) -> str:
    """Rule r of `space` in clingo syntax (safe: the variable is bound by a positive atom)."""
    conds = [space.conditions[i] for i in space.body[r] if i >= 0]
    return conditions_text(conds, space.head if head_name is None else head_name,
                           space.with_var, bias, signature)


def conditions_text(conds, head: str, with_var: bool, bias: Bias, signature) -> str:
    var = bias.var
    preds = {p.name: p for p in signature.features + signature.derived}
    lits: list[str] = []
    binds = False
    uses_var = with_var
    for c in conds:
        p = preds.get(c.feature) if c.feature else None
        over = bool(p is not None and p.args)
        uses_var |= over or c.op.startswith("index")
        args = [var] if over else []
        if c.op in (">=", "<=", "range"):
            atom = f"{c.feature}({','.join(args + [c.var])})"
            cmp = (f"{c.var} {c.op} {c.value}" if c.op != "range"
                   else f"{c.value} <= {c.var} <= {c.high}")
            lits += [atom, cmp]
            binds |= over
        elif c.op in ("bool", "not"):
            atom = f"{c.feature}({var})" if over else c.feature
            lits.append(atom if c.op == "bool" else f"not {atom}")
            binds |= over and c.op == "bool"
        else:
            lits.append(f"{var} {c.op[5:]} {c.value}")
    if uses_var and not binds:
        binder = next(p for p in signature.features
                      if p.args == (bias.entity,) and p.value is not None)
        lits.insert(0, f"{binder.name}({var},_)")
    head_atom = f"{head}({var})" if with_var else head
    return f"{head_atom} :- {', '.join(lits)}." if lits else f"{head_atom}."
