"""Compiled masks equal clingo's brave-optimal answers, on random programs and contexts.

Programs are drawn inside the supported fragment: random bodies (thresholds, chained
comparisons, arithmetic, negation, existential and anonymous variables, entity constants),
derived predicates in strata, a choice rule with conditional elements and random bounds,
weak constraints at several levels with integer and (negated) variable weights, integrity
constraints, and action rules that depend linearly on the chosen atoms. Every derived, chosen
and action atom is compared, not only the mask.
"""

from __future__ import annotations

import random

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pomcp_jax.asp import clingo_brave, compile_rules, context_facts, random_contexts, unrolled
from pomcp_jax.domain import ActionAtom, Predicate, Signature

ROCK = ("rock",)
MINI = Signature(
    entities=(("rock", 3),),
    values=(("lvl", (0, 1, 2, 3)),),
    features=(Predicate("g", ROCK, "lvl"), Predicate("d", ROCK, "lvl"), Predicate("s", ROCK),
              Predicate("m", ROCK), Predicate("n", (), "lvl"), Predicate("flag"),
              Predicate("e", ("rock", "rock"))),
    actions=(ActionAtom("a0", 0), ActionAtom("a1", 1), ActionAtom("a2", 2),
             ActionAtom("pick", 3, ROCK), ActionAtom("chk", 4, ROCK, offset_arg=True)),
)
OPS = ("<", "<=", ">", ">=", "=", "!=")


class _Gen:
    """Random rule text over MINI; every program is inside the compiler's fragment."""

    def __init__(self, r: random.Random):
        self.r = r
        self.fresh = 0
        self.derived: list[str] = []  # unary, choice-independent
        self.nullary: list[str] = []  # 0-ary, choice-independent
        self.pairs = False  # pr/2 defined
        self.tags = 0

    def var(self, stem: str) -> str:
        self.fresh += 1
        return f"{stem}{self.fresh}"

    def cmp(self, term: str) -> str:
        r = self.r
        if r.random() < 0.2:
            lo = r.randint(0, 2)
            return f"{lo} <= {term} <= {r.randint(lo, 3)}"
        return f"{term} {r.choice(OPS)} {r.randint(0, 3)}"

    def binder(self, v: str, allow_derived: bool = True) -> list[str]:
        """Positive literals that bind the entity variable v."""
        r = self.r
        options = ["g", "d", "s", "m"] + (["p"] if self.derived and allow_derived else [])
        kind = r.choice(options)
        if kind in "gd":
            x = self.var("V")
            return [f"{kind}({v},{x})", self.cmp(x)]
        if kind == "p":
            return [f"{r.choice(self.derived)}({v})"]
        return [f"{kind}({v})"]

    def literal(self, v: str | None) -> list[str]:
        r = self.r
        choices = ["flag", "n", "exists", "const"]
        if v is not None:
            choices += ["gd", "neg", "neg", "valcmp", "arith", "gconst", "entcmp"]
        if self.derived:
            choices += ["der"]
        if self.pairs and v is not None:
            choices += ["pair"]
        if v is not None:
            choices += ["edge"]
        if self.nullary:
            choices += ["null"]
        kind = r.choice(choices)
        if kind == "flag":
            return [r.choice(["flag", "not flag"])]
        if kind == "n":
            x = self.var("N")
            return [f"n({x})", self.cmp(x)]
        if kind == "exists":
            s = self.var("S")
            out = self.binder(s)
            if v is not None and r.random() < 0.4:
                out.append(f"{s} {r.choice(['!=', '<', '>', '='])} {v}")
            return out
        if kind == "const":
            c = r.randint(0, 2)
            return [r.choice([f"s({c})", f"not m({c})", f"g({c},{r.randint(0, 3)})",
                              "not s(_)", "m(_)"])]
        if kind == "gd":
            return self.binder(v, allow_derived=False)
        if kind == "neg":
            return [r.choice([f"not s({v})", f"not m({v})", f"not g({v},{r.randint(0, 3)})"])]
        if kind == "valcmp":
            a, b = self.var("V"), self.var("D")
            return [f"g({v},{a})", f"d({v},{b})", f"{a} {r.choice(OPS)} {b}"]
        if kind == "arith":
            a, b = self.var("V"), self.var("D")
            return [f"g({v},{a})", f"d({v},{b})",
                    f"{a} {r.choice(['+', '-', '*'])} {b} {r.choice(OPS)} {r.randint(-1, 5)}"]
        if kind == "gconst":
            return [f"g({v},{r.randint(0, 3)})"]
        if kind == "entcmp":
            return [f"{v} {r.choice(OPS)} {r.randint(0, 2)}"]
        if kind == "edge":
            s = self.var("S")
            return r.choice([[f"e({v},{s})"], [f"e({s},{v})", f"not s({s})"], [f"e({v},{v})"],
                             [f"not e({v},{r.randint(0, 2)})"], [f"e(_,{v})"]])
        if kind == "pair":
            return [r.choice([f"pr({v},_)", f"pr(_,{v})", f"pr({v},{v})",
                              f"not pr({v},{r.randint(0, 2)})"])]
        if kind == "der":
            p = r.choice(self.derived)
            if v is not None:
                return [r.choice([f"{p}({v})", f"not {p}({v})"])]
            return [r.choice([f"{p}(_)", f"not {p}(_)", f"{p}({r.randint(0, 2)})"])]
        q = r.choice(self.nullary)
        return [r.choice([q, f"not {q}"])]

    def body(self, v: str | None, extra: int) -> str:
        lits = self.binder(v) if v is not None else []
        for _ in range(extra):
            lits += self.literal(v)
        if not lits:
            lits = self.literal(None)
        self.r.shuffle(lits)
        return ", ".join(lits)

    def tag(self) -> int:
        self.tags += 1
        return self.tags

    def program(self) -> str:
        r = self.r
        lines = []
        for i in range(r.randint(0, 3)):
            name = f"p{i}"
            for _ in range(r.randint(1, 2)):
                lines.append(f"{name}(R) :- {self.body('R', r.randint(0, 2))}.")
            self.derived.append(name)
            if r.random() < 0.2:
                lines.append(f"{name}({r.randint(0, 2)}).")
        if r.random() < 0.5:
            lines.append(f"q0 :- {self.body(None, r.randint(1, 2))}.")
            self.nullary.append("q0")
        if r.random() < 0.3:
            for head in r.sample(["pr(R,S) :- e(R,S)", "pr(S,R) :- e(R,S)", "pr(R,R) :- s(R)",
                                  f"pr({r.randint(0, 2)},R) :- m(R)"], r.randint(1, 3)):
                extra = self.literal("R")
                lines.append(f"{head}, {', '.join(extra)}.")
            self.pairs = True
        chosen = r.random() < 0.7
        if chosen:
            parts = [f"t(R) : {self.body('R', r.randint(0, 1))}"
                     for _ in range(r.randint(1, 2))]
            if r.random() < 0.2:
                parts.append(f"t({r.randint(0, 2)}) : {self.body(None, 1)}")
            nullary_choice = r.random() < 0.2
            if nullary_choice:
                parts.append(f"w : {self.body(None, 1)}")
            elements = " ; ".join(parts)
            lower = r.choice(["", "", "0", "1", "1", "2"])
            upper = r.choice(["", "1", "1", "2", "3"])
            head = f"{lower}{{ {elements} }}{upper}"
            if r.random() < 0.4:
                head += f" :- {self.body(None, 1)}"
            if r.random() < 0.15:  # per-instance choice, global variable R
                head = f"{{ t(R) }} :- {self.body('R', 1)}"
                nullary_choice = False
            lines.append(head + ".")
            levels = [1, 2, 3]
            if nullary_choice:
                lines.append(f":~ w. [{r.randint(-2, 2)}@{r.choice(levels)}, {self.tag()}]")
            if r.random() < 0.2:
                c = r.randint(0, 2)
                lines.append(f":~ t({c}), {self.body(None, 1)}. "
                             f"[{r.randint(-2, 2)}@{r.choice(levels)}, {self.tag()}]")
            for _ in range(r.randint(0, 3)):
                tag = self.tag()
                lits = ["t(R)"]
                weight = str(r.randint(-2, 2))
                terms = [str(tag), "R"]
                if r.random() < 0.6:
                    x = self.var("V")
                    lits += [f"{r.choice('gd')}(R,{x})"]
                    weight = r.choice([x, f"-{x}", f"{x}+1", f"2*{x}"])
                    terms.append(x)
                if r.random() < 0.3:
                    lits += self.literal("R")
                if r.random() < 0.2:
                    s = self.var("S")
                    lits += [f"s({s})"]
                    terms.append(s)
                level = r.choice(levels)
                if r.random() < 0.2:
                    lines.append(f"#minimize {{ {weight}@{level}, {', '.join(terms)} : "
                                 f"{', '.join(lits)} }}.")
                else:
                    lines.append(f":~ {', '.join(lits)}. [{weight}@{level}, "
                                 f"{', '.join(terms)}]")
            if r.random() < 0.2:
                lines.append(f":- t(R), {self.body('R', 0)}.")
            if r.random() < 0.2:
                lines.append("u(R) :- t(R), g(R,V), V >= 1.")
        second = r.random() < 0.2
        if second:
            lines.append(f"{{ t2(R) : {self.body('R', 1)} }} {r.choice(['', '1', '2'])}.")
            lines.append(f":~ t2(R), d(R,V). [V-1@2, {self.tag()}, R]")
        if r.random() < 0.15:
            lines.append(f":- {self.body(None, 1)}.")
        for head in ("a0", "a1", "a2", "pick(R)", "chk(R)"):
            for _ in range(r.randint(0, 2)):
                lit_var = "R" if "(" in head else r.choice(["R", None])
                body = self.body(lit_var, r.randint(0, 2))
                if chosen and r.random() < 0.5:
                    dep = "u" if "u(R)" in "\n".join(lines) and r.random() < 0.5 else "t"
                    if second and r.random() < 0.4:
                        dep = "t2"
                    body = (f"{dep}(R), " if lit_var == "R" else f"{dep}(_), ") + body
                lines.append(f"{head} :- {body}.")
        return "\n".join(lines) + "\n"


def _atoms_from_tables(compiled, derived, i) -> set[str]:
    names = {k: name for (k, _), name in zip(compiled.tables, derived)}
    out = set()
    for (name, arity), _ in compiled.tables:
        table = np.asarray(derived[names[(name, arity)]][i])
        for index in zip(*np.nonzero(table)) if arity else ([()] if table else []):
            args = ",".join(str(int(j)) for j in index)
            out.add(f"{name}({args})" if arity else name)
    return out


def _check_program(text: str, seed: int, n_contexts: int) -> None:
    compiled = compile_rules(text, MINI)
    contexts = random_contexts(MINI, n_contexts, seed)
    mask, derived = compiled.evaluate(contexts, xp=np)
    keys = {k for k, _ in compiled.tables}
    for i in range(n_contexts):
        facts = context_facts({k: v[i] for k, v in contexts.items()}, MINI)
        brave = clingo_brave(text, facts)
        want = {str(s) for s in brave or () if (s.name, len(s.arguments)) in keys}
        got = _atoms_from_tables(compiled, derived, i)
        assert got == want, f"program:\n{text}\nfacts: {facts}\ncompiled {got}\nclingo {want}"
        want_actions = set()
        for s in brave or ():
            if s.name in ("a0", "a1", "a2"):
                want_actions.add(int(s.name[1]))
            elif s.name == "pick":
                want_actions.add(3)
            elif s.name == "chk":
                want_actions.add(4 + s.arguments[0].number)
        assert set(np.flatnonzero(mask[i]).tolist()) == want_actions, (text, facts)


@settings(max_examples=250, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.randoms(use_true_random=False), st.integers(0, 2**31 - 1))
def test_random_programs_compile_to_clingo_brave_optimal_atoms(rand, seed):
    _check_program(_Gen(rand).program(), seed, 6)


@pytest.mark.slow
@settings(max_examples=3000, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.randoms(use_true_random=False), st.integers(0, 2**31 - 1))
def test_many_random_programs_compile_to_clingo_brave_optimal_atoms(rand, seed):
    _check_program(_Gen(rand).program(), seed, 10)


def test_generator_exercises_choices_weak_constraints_and_negation():
    texts = [_Gen(random.Random(i)).program() for i in range(200)]
    joined = "\n".join(texts)
    for construct in (":~", "{ t(R)", "not ", "<=", "@3", "-V", ":- t(R)", "u(R) :- t(R)",
                      "chk(R) :- t(R)", "not s(_)", "#minimize", "t2(R)", "w :", "pr(R,R)",
                      "e(R,R)", ":~ t(0)", "{ t(R) } :-"):
        assert construct in joined, construct


def test_jax_evaluation_equals_numpy_evaluation_on_random_programs():
    for i in range(5):
        compiled = compile_rules(_Gen(random.Random(1000 + i)).program(), MINI)
        contexts = random_contexts(MINI, 16, i)
        want_mask, want = compiled.evaluate(contexts, xp=np)
        got_mask, got = compiled.evaluate(contexts)
        np.testing.assert_array_equal(np.asarray(got_mask), want_mask)
        for name in want:
            np.testing.assert_array_equal(np.asarray(got[name]), want[name])


def test_unrolled_evaluation_equals_numpy_evaluation_on_random_programs():
    """One context at a time (the planner's path), traced and folded from constants alike."""
    for i in range(40):
        compiled = compile_rules(_Gen(random.Random(2000 + i)).program(), MINI)
        contexts = random_contexts(MINI, 8, i)
        want = compiled.mask(contexts, xp=np)
        traced = jax.vmap(compiled.mask)({k: jnp.asarray(v) for k, v in contexts.items()})
        np.testing.assert_array_equal(np.asarray(traced), want)
        for j in range(8):  # numpy inputs: every operation folds to a Python constant
            folded, _ = compiled.evaluate({k: v[j] for k, v in contexts.items()}, unrolled)
            np.testing.assert_array_equal(folded.astype(bool), want[j])
