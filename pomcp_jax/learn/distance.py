"""The paper's rule distance (section 6.5.2): |atoms of the union| - |atoms of both|.

A rule is read as a set of *slots*: its head, each feature atom (`guess`), each
boolean literal (`not sampled`), and each bound on a variable named by what binds it
(`guess >=`, `level index <=`); a range `70 <= V <= 80` is two bounds. Variable names do not
matter. Slots present in both rules with different values count once, as the paper counts
"the different upper bound on distance D" once: distance = |slots of either| - |slots equal
in both|. The paper's example gives 5, as printed. Bare binder atoms (`guess(R,_)`) carry no
condition and are ignored. Rule sets are compared per head predicate by a minimum-cost
matching; an unmatched rule costs its size. `cand` (a choice's candidates) reads as target.
"""

from __future__ import annotations

import itertools
import os

from pomcp_jax.asp.parse import AtomLit, Compare, Num, Var, parse_program

ALIASES = {"cand": "target", "cand_target": "target"}


def _num(term):
    if isinstance(term, Num):
        return term.value
    if hasattr(term, "arg") and isinstance(term.arg, Num):  # Neg
        return -term.arg.value
    return None


def rule_slots(rule) -> dict[tuple, object]:
    """slot -> value for one parsed rule."""
    head = ALIASES.get(rule.head.name, rule.head.name)
    slots: dict[tuple, object] = {("head", head): True}
    binder: dict[str, str] = {}
    for lit in rule.body:  # a variable is named by the atom whose value it is
        if isinstance(lit, AtomLit):
            args = lit.atom.args
            for pos, t in enumerate(args):
                if isinstance(t, Var) and not t.anonymous:
                    name = lit.atom.name if pos == len(args) - 1 else "index"
                    if binder.get(t.name, "index") == "index":
                        binder[t.name] = name
    for lit in rule.body:
        if isinstance(lit, AtomLit):
            a = lit.atom
            value_var = a.args[-1] if len(a.args) >= 2 else None
            if isinstance(value_var, Var) and value_var.anonymous:
                continue  # a bare binder
            slots[("not" if lit.negated else "atom", a.name)] = True
        elif isinstance(lit, Compare):
            left, right, op = lit.left, lit.right, lit.op
            if isinstance(left, Var) and _num(right) is not None:
                var, value = left.name, _num(right)
            elif isinstance(right, Var) and _num(left) is not None:
                var, value = right.name, _num(left)
                op = {"<=": ">=", ">=": "<=", "<": ">", ">": "<"}.get(op, op)
            else:
                slots[("cmp", str(lit))] = True
                continue
            if op == "<":
                op, value = "<=", value - 1
            elif op == ">":
                op, value = ">=", value + 1
            slots[("bound", binder.get(var, var), op)] = value
    return slots


def slot_distance(a: dict, b: dict) -> int:
    union = set(a) | set(b)
    same = sum(1 for k in set(a) & set(b) if a[k] == b[k])
    return len(union) - same


def program_rules(source) -> list[dict]:
    """The slot sets of the normal rules of a rule file or text (choices read as heads)."""
    text = source
    if isinstance(source, (str, os.PathLike)) and os.path.exists(os.fspath(source)):
        with open(source) as f:
            text = f.read()
    return [rule_slots(r) for r in parse_program(text).rules]


def set_distance(a: list[dict], b: list[dict]) -> int:
    """Minimum-cost matching distance between two rule lists with the same head."""
    if len(a) < len(b):
        a, b = b, a
    best = None
    for perm in itertools.permutations(range(len(a)), len(b)):
        d = sum(slot_distance(a[i], b[j]) for j, i in enumerate(perm))
        d += sum(len(a[i]) for i in set(range(len(a))) - set(perm))
        best = d if best is None else min(best, d)
        if len(a) > 7:
            break
    return best if best is not None else sum(len(r) for r in a)


def distance(learned, reference) -> dict[str, dict]:
    """Per head: {distance, reference_size, normalized} between two rule files/texts."""
    la, lb = program_rules(learned), program_rules(reference)
    heads = sorted({k[1] for r in la + lb for k in r if k[0] == "head"})
    out = {}
    for h in heads:
        ra = [r for r in la if ("head", h) in r]
        rb = [r for r in lb if ("head", h) in r]
        d = set_distance(ra, rb)
        size = sum(len(r) for r in rb)
        out[h] = {"distance": d, "reference_size": size,
                  "normalized": d / size if size else float(d > 0)}
    return out
