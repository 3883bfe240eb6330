"""The clingo reference (fresh Control and reused engine), the verifier and its CLI."""

from __future__ import annotations

import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import domains
from pomcp_jax import cli
from pomcp_jax.asp import (
    ClingoEngine,
    clingo_mask_fn,
    clingo_suggested,
    compile_rules,
    context_facts,
    random_contexts,
    verify_rules,
)
from pomcp_jax.asp import verify as verify_module

ROCKSAMPLE = domains.make("rocksample", size=12, rocks=4).signature
BATTERY = domains.make("battery").signature
SHIPPED = [("rules/rocksample_paper.lp", ROCKSAMPLE), ("rules/battery_paper.lp", BATTERY)]


def test_context_facts_write_functional_boolean_and_nullary_atoms():
    ctx = random_contexts(BATTERY, 1, seed=0)
    one = {k: v[0] for k, v in ctx.items()}
    one["at_station"] = np.array(True)
    one["dist_next"] = np.array(3)
    facts = context_facts(one, BATTERY)
    assert f"guess(0,{int(one['guess'][0])})." in facts
    assert "dist_next(3)." in facts and "at_station." in facts
    one["at_station"] = np.array(False)
    assert "at_station" not in context_facts(one, BATTERY)


def test_random_contexts_are_drawn_from_the_signature_ranges():
    ctx = random_contexts(ROCKSAMPLE, 500, seed=1)
    assert ctx["guess"].shape == (500, 4) and ctx["num_sampled"].shape == (500,)
    assert set(np.unique(ctx["guess"])) == set(range(0, 101, 10))
    assert set(np.unique(ctx["num_sampled"])) == {0, 25, 50, 75, 100}
    assert ctx["sampled"].dtype == bool and 0.3 < ctx["sampled"].mean() < 0.7
    np.testing.assert_array_equal(ctx["dist"], random_contexts(ROCKSAMPLE, 500, 1)["dist"])


def test_clingo_suggested_maps_offset_actions_and_extra_arguments():
    sig = ROCKSAMPLE
    text = "check(R) :- sampled(R). east(R) :- dist(R,0). sample(R) :- dist(R,1)."
    assert clingo_suggested(text, "sampled(2). dist(3,0). dist(1,1).", sig) == {7, 1, 4}
    assert clingo_suggested(text + " :- sampled(2).", "sampled(2).", sig) == set()


@pytest.mark.parametrize("path,signature", SHIPPED, ids=["rocksample", "battery"])
def test_shipped_rule_files_agree_with_clingo_on_random_contexts(path, signature):
    report = verify_rules(path, signature, random_contexts(signature, 600, seed=7))
    assert report.checked == 600
    assert report.disagreements == 0, report.text()


def test_verify_reports_disagreements_with_the_context_and_both_answers(monkeypatch):
    monkeypatch.setattr(verify_module.ClingoEngine, "__call__",
                        lambda self, one: np.arange(self.num_actions) == 0)
    report = verify_rules("rules/battery_paper.lp", BATTERY, random_contexts(BATTERY, 20, 0),
                          max_examples=3)
    assert report.disagreements > 0 and len(report.examples) == 3
    first = report.examples[0]
    assert "guess(0," in first.facts and first.clingo == (0,)
    assert "clingo:   {0:check}" in report.text(("check", "advance", "recharge"))


@pytest.mark.parametrize("path,signature", SHIPPED, ids=["rocksample", "battery"])
def test_reused_clingo_engine_equals_a_fresh_control_per_context(path, signature):
    engine = ClingoEngine(path, signature)
    text = pathlib.Path(path).read_text()
    ctx = random_contexts(signature, 150, seed=11)
    for i in range(150):
        one = {k: v[i] for k, v in ctx.items()}
        want = clingo_suggested(text, context_facts(one, signature), signature)
        assert set(np.flatnonzero(engine(one)).tolist()) == want


def test_clingo_mask_fn_runs_under_jit_and_vmap_and_equals_the_compiled_mask():
    path = "rules/rocksample_paper.lp"
    ctx = random_contexts(ROCKSAMPLE, 40, seed=12)
    slow = jax.jit(jax.vmap(clingo_mask_fn(path, ROCKSAMPLE, num_actions=9)))
    got = slow({k: jnp.asarray(v) for k, v in ctx.items()})
    want = compile_rules(path, ROCKSAMPLE).mask(ctx, xp=np)
    np.testing.assert_array_equal(np.asarray(got), want)


def test_cli_verify_exits_0_without_disagreements(capsys):
    code = cli.main(["verify", "rules/battery_paper.lp", "--domain", "battery", "--random",
                     "200", "--seed", "3"])
    out = capsys.readouterr().out
    assert code == 0
    assert "contexts checked: 200" in out and "disagreements: 0" in out


def test_cli_verify_exits_1_with_disagreements(monkeypatch, capsys):
    monkeypatch.setattr(verify_module.ClingoEngine, "__call__",
                        lambda self, one: np.zeros(self.num_actions, bool))
    code = cli.main(["verify", "rules/battery_paper.lp", "--domain", "battery", "--random",
                     "50"])
    out = capsys.readouterr().out
    assert code == 1
    assert "compiled: {" in out and "clingo:   {}" in out and "context 0: guess(0," in out


def test_cli_verify_rejects_a_missing_or_unsupported_trace_file(tmp_path, capsys):
    code = cli.main(["verify", "rules/battery_paper.lp", "--domain", "battery", "--traces",
                     str(tmp_path / "none.npz")])
    assert code == 2 and "does not exist" in capsys.readouterr().err
    trace = tmp_path / "t.npz"
    trace.write_bytes(b"x")
    code = cli.main(["verify", "rules/battery_paper.lp", "--domain", "battery", "--traces",
                     str(trace)])
    assert code == 2 and "corrupt or truncated" in capsys.readouterr().err


def test_cli_compile_prints_the_signature_and_the_compiled_rules(capsys):
    code = cli.main(["compile", "rules/rocksample_paper.lp", "--domain", "rocksample",
                     "--size", "12", "--rocks", "4"])
    out = capsys.readouterr().out
    assert code == 0
    assert "# signature: entities rock=4" in out and "guess(rock,percent)" in out
    assert "choice over target/1" in out and "5:check0" in out


@pytest.mark.slow
def test_cli_verify_paper_rocksample_rules_on_5000_random_contexts(capsys):
    code = cli.main(["verify", "rules/rocksample_paper.lp", "--domain", "rocksample",
                     "--size", "12", "--rocks", "4", "--random", "5000"])
    assert code == 0
    assert "contexts checked: 5000\ndisagreements: 0" in capsys.readouterr().out


def _walk_features(domain, episodes: int, steps: int, seed: int) -> dict[str, np.ndarray]:
    """Feature arrays of the states of a few random legal walks (consistent contexts)."""
    step, features = jax.jit(domain.step), jax.jit(domain.features)
    update, legal = jax.jit(domain.update_summary), jax.jit(domain.legal_actions)
    rng = np.random.default_rng(seed)
    key = jax.random.PRNGKey(seed)
    out = []
    for _ in range(episodes):
        key, k1, k2 = jax.random.split(key, 3)
        instance = domain.sample_instance(k1)
        state = domain.sample_state(k2, instance)
        summary = domain.initial_summary(instance)
        for _ in range(steps):
            out.append({k: np.asarray(v) for k, v in features(summary, state, instance).items()})
            key, k3 = jax.random.split(key)
            action = jnp.int32(rng.choice(np.flatnonzero(np.asarray(legal(state, instance)))))
            after, obs, _, done = step(k3, state, action, instance)
            summary = update(summary, state, action, obs, instance)
            state = after
            if bool(done):
                break
    return {k: np.stack([o[k] for o in out]) for k in out[0]}


@pytest.mark.parametrize("name,path", [("rocksample", "rules/rocksample_paper.lp"),
                                       ("battery", "rules/battery_paper.lp")])
def test_shipped_rules_agree_with_clingo_on_features_of_real_domain_states(name, path):
    domain = domains.make(name)
    contexts = _walk_features(domain, episodes=3, steps=15, seed=5)
    report = verify_rules(path, domain.signature, contexts)
    assert report.checked >= 15 and report.disagreements == 0, report.text()


def _rock_contexts():
    """Hypothesis contexts for 4 rocks, biased to the thresholds the paper's rules test."""
    rocks = 4

    def vec(values):
        return st.lists(st.sampled_from(values), min_size=rocks, max_size=rocks).map(np.array)

    flags = st.lists(st.booleans(), min_size=rocks, max_size=rocks).map(np.array)
    return st.fixed_dictionaries({
        "guess": vec([0, 10, 40, 50, 60, 70, 80, 90, 100]), "dist": vec([0, 1, 2, 5, 8, 9, 22]),
        "delta_x": vec([-11, -1, 0, 1, 11]), "delta_y": vec([-11, -1, 0, 1, 11]),
        "min_dist": flags, "max_dist": flags, "best_guess": flags, "worst_guess": flags,
        "sampled": flags, "num_sampled": st.sampled_from([0, 25, 50, 75, 100]).map(np.array)})


_PAPER_ROCKS = compile_rules("rules/rocksample_paper.lp", ROCKSAMPLE)
_PAPER_TEXT = pathlib.Path("rules/rocksample_paper.lp").read_text()


@settings(max_examples=300, deadline=None, derandomize=True)
@given(_rock_contexts())
def test_paper_rocksample_rules_equal_clingo_on_threshold_biased_contexts(ctx):
    want = clingo_suggested(_PAPER_TEXT, context_facts(ctx, ROCKSAMPLE), ROCKSAMPLE)
    got = set(np.flatnonzero(_PAPER_ROCKS.mask(ctx, xp=np)).tolist())
    assert got == want, context_facts(ctx, ROCKSAMPLE)
