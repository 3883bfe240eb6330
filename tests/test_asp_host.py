"""The host conventions (docs/domains.md, "What a rule file means"): `#show` and declared
`#external` domains.

The reference here is written out independently of `pomcp_jax.asp.host` and the engine: one
fresh Control per context, the undeclared features added as facts, the declared ones set with
`assign_external` (which does nothing for an atom the file did not declare), and the actions
read from clingo's output (`model.symbols(shown=True)`), as the authors' planner reads them.
"""

from __future__ import annotations

import itertools
import random

import clingo
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_asp_equivalence import MINI, _Gen

import domains
from pomcp_jax import cli
from pomcp_jax.asp import compile_rules, random_contexts, verify_rules
from pomcp_jax.asp.host import suggested_from_atoms

BATTERY = domains.make("battery", length=75).signature
SIGNATURES = ("a0/0", "a1/0", "a2/0", "pick/1", "chk/1", "chk/2", "q0/0", "t/1")


def host_suggested(text: str, context: dict, signature, declared: set[str]) -> set[int]:
    """Shown brave-optimal actions, the context set as a host sets it (see module doc)."""
    ctl = clingo.Control(["--opt-mode=optN", "--enum-mode=brave", "--models=0", "--warn=none"])
    ctl.add("base", [], text)
    sizes, facts, assign = dict(signature.entities), [], []
    for pred in signature.features:
        arr = np.asarray(context[pred.name])
        for index in itertools.product(*(range(sizes[d]) for d in pred.args)):
            if pred.value is None and not arr[index]:
                continue
            args = [clingo.Number(i) for i in index]
            if pred.value is not None:
                args.append(clingo.Number(int(arr[index])))
            (assign if pred.name in declared else facts).append(clingo.Function(pred.name, args))
    ctl.add("base", [], " ".join(f"{s}." for s in facts))
    ctl.ground([("base", [])])
    for sym in assign:
        ctl.assign_external(sym, True)  # an undeclared atom: nothing happens, as for a host
    found = []
    ctl.solve(on_model=lambda m: found.append((m.optimality_proven or not m.cost,
                                               m.symbols(shown=True))))
    proven = [atoms for ok, atoms in found if ok]
    return suggested_from_atoms(proven[-1] if proven else (), signature)


def _shows(r: random.Random) -> tuple[str, set[str]]:
    """Random `#show` lines (text) and the signatures they leave shown (None: all)."""
    kind = r.random()
    if kind < 0.2:
        return "", set(SIGNATURES)
    if kind < 0.3:
        return "#show.\n", set()
    chosen = set(r.sample(SIGNATURES, r.randint(1, 4)))
    return "".join(f"#show {s}.\n" for s in sorted(chosen)), chosen


def _externals(r: random.Random) -> tuple[str, set[str]]:
    """Random `#external` declarations with conditions over MINI's features."""
    lines, declared = [], set()
    if r.random() < 0.5:
        rocks = sorted(r.sample(range(3), r.randint(1, 3)))
        levels = sorted(r.sample(range(4), r.randint(1, 4)))
        name = r.choice("gd")
        lines += [f"xr({';'.join(map(str, rocks))}).", f"xv({levels[0]}..{levels[-1]}).",
                  f"#external {name}(R,V) : xr(R), xv(V)."]
        declared.add(name)
    if r.random() < 0.4:
        lines.append(f"#external s({r.randint(0, 2)}).")
        declared.add("s")
    if r.random() < 0.3:
        lines.append("#external flag.")
        declared.add("flag")
    if r.random() < 0.3:
        lines.append(f"#external n({r.randint(0, 3)}).")
        declared.add("n")
    return "\n".join(lines) + "\n", declared


def _check(rand: random.Random, seed: int, n_contexts: int) -> None:
    shows, _ = _shows(rand)
    externals, declared = _externals(rand)
    text = _Gen(rand).program() + shows + externals
    compiled = compile_rules(text, MINI)
    contexts = random_contexts(MINI, n_contexts, seed)
    mask = compiled.mask(contexts, xp=np)
    for i in range(n_contexts):
        one = {k: v[i] for k, v in contexts.items()}
        want = host_suggested(text, one, MINI, declared)
        assert set(np.flatnonzero(mask[i]).tolist()) == want, (text, one)


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.randoms(use_true_random=False), st.integers(0, 2**31 - 1))
def test_random_programs_with_random_show_and_externals_equal_a_clingo_host(rand, seed):
    _check(rand, seed, 6)


@pytest.mark.slow
@settings(max_examples=1500, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.randoms(use_true_random=False), st.integers(0, 2**31 - 1))
def test_many_random_programs_with_show_and_externals_equal_a_clingo_host(rand, seed):
    _check(rand, seed, 10)


def test_show_leaving_out_an_action_atom_removes_it_from_the_mask():
    text = "a0 :- flag. a1 :- flag. #show a0/0."
    compiled = compile_rules(text, MINI)
    ctx = random_contexts(MINI, 50, seed=1)
    mask = compiled.mask(ctx, xp=np)
    assert mask[:, 0].any() and not mask[:, 1].any()
    assert verify_rules(compiled, MINI, ctx).ok


def test_show_term_of_an_action_atom_is_refused_naming_it():
    with pytest.raises(ValueError, match=r"#show of the term a0/0 .*not supported"):
        compile_rules("#show a0 : flag.", MINI)


def test_undeclared_external_atoms_are_false_and_undeclared_features_are_facts():
    text = "xv(1;2). #external g(R,V) : xv(V), R = 0..2. a0 :- g(_,3). a1 :- g(_,2). " \
           "a2 :- d(_,3)."
    compiled = compile_rules(text, MINI)
    ctx = {"g": np.array([3, 2, 0]), "d": np.array([3, 0, 0]), "s": np.zeros(3, bool),
           "m": np.zeros(3, bool), "n": np.int32(0), "flag": np.bool_(False),
           "e": np.zeros((3, 3), bool)}
    assert np.flatnonzero(compiled.mask(ctx, xp=np)).tolist() == [1, 2]
    assert host_suggested(text, ctx, MINI, {"g"}) == {1, 2}


def _battery_context(guess, dist_next=3, at_station=False):
    return {"guess": np.asarray(guess, np.int32), "dist_next": np.int32(dist_next),
            "at_station": np.bool_(at_station)}


def test_authors_battery_file_advance_needs_a_declared_guess_of_at_least_70():
    compiled = compile_rules("rules/battery_authors.lp", BATTERY)
    advance = 1
    no = _battery_context([100] * 9 + [90, 80])  # L <= 8 only at 100 (undeclared) -> false
    assert not compiled.mask(no, xp=np)[advance]
    low = _battery_context([100] * 5 + [60] * 4 + [90, 90])  # declared, but < 70
    assert not compiled.mask(low, xp=np)[advance]
    yes = _battery_context([100] * 8 + [90, 90, 90])  # guess(8,90)
    assert compiled.mask(yes, xp=np)[advance]
    assert np.asarray(compiled.mask(yes))[advance]  # the jitted single-context path too
    for ctx in (no, low, yes):
        assert host_suggested(compiled.program.text, ctx, BATTERY,
                              {"guess", "dist_next", "at_station"}) == \
            set(np.flatnonzero(compiled.mask(ctx, xp=np)).tolist())


def test_authors_battery_check_sees_only_declared_distances_and_const_widens_them():
    check = 0
    far = _battery_context([0] * 11, dist_next=9)  # dist_next(9) undeclared (max_dist=6)
    assert not compile_rules("rules/battery_authors.lp", BATTERY).mask(far, xp=np)[check]
    wide = compile_rules("rules/battery_authors.lp", BATTERY, consts={"max_dist": 9})
    assert wide.mask(far, xp=np)[check]


def test_cli_verifies_the_authors_battery_file_with_no_disagreement(capsys):
    code = cli.main(["verify", "rules/battery_authors.lp", "--domain", "battery",
                     "--length", "75"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "disagreements: 0" in out


def test_undeclared_context_atoms_are_listed_for_explanations():
    from pomcp_jax.asp.host import undeclared

    compiled = compile_rules("rules/battery_authors.lp", BATTERY)
    ctx = _battery_context([100] + [50] * 10, dist_next=9, at_station=True)
    assert undeclared(dict(compiled.declared), BATTERY, ctx) == ["dist_next(9)", "guess(0,100)"]
