"""The parser's IR, and one clear error (file, line, construct) for everything outside it."""

from __future__ import annotations

import pathlib

import pytest

import domains
from pomcp_jax import cli
from pomcp_jax.asp import AspError, compile_rules, parse_text
from pomcp_jax.asp.parse import AtomLit, Compare, Interval, Neg, Num, Var

CORPUS = sorted(pathlib.Path("tests/data/asp").glob("*.lp"))
ROCKSAMPLE = domains.make("rocksample", size=12, rocks=4).signature


def _expected(path: pathlib.Path) -> str:
    first = path.read_text().splitlines()[0]
    assert first.startswith("% expect: "), path
    return f"{path}:{first[len('% expect: '):]}"


def test_corpus_is_not_empty():
    assert len(CORPUS) >= 25


@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.stem)
def test_malformed_file_raises_one_error_naming_file_line_and_construct(path):
    with pytest.raises(AspError) as error:
        compile_rules(str(path), ROCKSAMPLE)
    assert str(error.value) == _expected(path)


@pytest.mark.parametrize("path", CORPUS[:3] + [pathlib.Path("tests/data/asp/syntax_error.lp")],
                         ids=lambda p: p.stem)
def test_cli_reports_malformed_file_in_one_line_with_exit_2(path, capsys):
    code = cli.main(["compile", str(path), "--domain", "rocksample", "--size", "12",
                     "--rocks", "4"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.strip().count("\n") == 0
    assert _expected(path) in err
    assert "Traceback" not in err


def test_missing_rule_file_is_a_clear_error():
    with pytest.raises(AspError, match="missing.lp: cannot read rule file"):
        compile_rules("missing.lp", ROCKSAMPLE)


def test_parser_splits_chained_comparisons_and_numbers_anonymous_variables():
    prog = parse_text("t(R) :- guess(R,V), not sampled(R), 70 <= V <= 80, cand(_), cand(_).")
    body = prog.rules[0].body
    assert body[1] == AtomLit(body[1].atom, negated=True)
    assert body[2] == Compare("<=", Num(70), Var("V"))
    assert body[3] == Compare("<=", Var("V"), Num(80))
    assert body[4].atom.args[0] != body[5].atom.args[0]
    assert body[4].atom.args[0].anonymous


def test_parser_reads_consts_externals_shows_facts_choices_and_weak_constraints():
    prog = parse_text("""
        #program base.
        #const k = 2.
        #external guess(R,V) : rock(R), percent(V).
        #show east/0.
        rock(0..3).
        0 { target(R) : dist(R,D), D <= 1 ; target(R) : cand(R) } k.
        1 { other(R) : cand(R) } = 1 :- cand(_).
        :~ target(R), min_dist(R), guess(R,V). [-V@2, R, V]
        #minimize { D@1,R : target(R), dist(R,D) }.
    """)
    assert prog.consts == (("k", 2),)
    assert prog.externals[0].atom.name == "guess"
    assert prog.rules[0].head.args == (Interval(0, 3),)
    first, second = prog.choices
    assert (first.lower, first.upper, len(first.elements)) == (0, 2, 2)
    assert (second.lower, second.upper) == (1, 1)
    weak, minimize = prog.weaks
    assert (weak.weight, weak.level, weak.terms) == (Neg(Var("V")), 2, (Var("R"), Var("V")))
    assert (minimize.weight, minimize.level) == (Var("D"), 1)


def test_strict_choice_bounds_become_inclusive_bounds():
    prog = parse_text("1 < { a ; b ; c } < 3.")
    assert (prog.choices[0].lower, prog.choices[0].upper) == (2, 2)


def _walked(text: str):
    """The Program the AST walk alone gives (no fast path for common rules)."""
    import clingo.ast as A

    from pomcp_jax.asp import parse as P

    statements = []
    A.parse_string(P.prepare(text, "<string>", None), statements.append)
    parser = P._Parser("<string>", {}, fast=False)
    parser.definitions(statements)
    for statement in statements:
        parser.statement(statement)
    return parser.program(text)


def test_the_fast_path_for_common_rules_reads_them_as_the_ast_walk_does():
    import random

    from test_asp_equivalence import _Gen

    texts = [p.read_text() for p in sorted(pathlib.Path("rules").glob("*.lp"))]
    texts += [_Gen(random.Random(i)).program() for i in range(60)]
    texts.append("sample(R) :- guess(R,V), V >= 5, not sampled(R), dist(R,_), _ = 3.\n"
                 "east :- not sampled(_). p(-3). q(X) :- dist(X,-2), X != 1.")
    for text in texts:
        assert parse_text(text) == _walked(text), text
