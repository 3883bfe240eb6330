"""The worked example domain (examples/corridor.py) as a user's plugin, and the step-by-step
planning API (pomcp_jax.planner, examples/step_by_step.py)."""

from __future__ import annotations

import json
import os
import sys

import jax.numpy as jnp
import numpy as np
import pytest

import domains
from pomcp_jax import cli, planner, rng
from pomcp_jax import sweep as sweeps
from pomcp_jax.asp import compile_rules, random_contexts, verify_rules

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PLUGIN = "examples.corridor:make"
RULES = "examples/corridor.lp"


@pytest.fixture
def outside_the_path(monkeypatch):
    """The repository root as the working directory but not on sys.path, as for the
    installed `pomcp-jax` executable."""
    monkeypatch.chdir(REPO)
    monkeypatch.setattr(sys, "path", [p for p in sys.path
                                      if os.path.abspath(p or ".") != REPO])


def corridor(length: int = 8):
    return domains.make(PLUGIN, length=length)


def test_plugin_resolves_from_the_working_directory(outside_the_path, monkeypatch):
    for name in [m for m in sys.modules if m == "examples" or m.startswith("examples.")]:
        monkeypatch.delitem(sys.modules, name)  # imported afresh, from the working directory
    found = domains.spec(PLUGIN)
    assert list(found.options) == ["length"]
    assert domains.make(PLUGIN, length=5).length == 5


@pytest.mark.parametrize("name, message", [
    ("examples.nowhere:make", "no module named 'examples.nowhere'"),
    ("examples.corridor:nothing", "has no attribute 'nothing'"),
    ("examples.corridor:P_DRAFT", "'P_DRAFT' is not callable"),
    ("examples.corridor:CorridorInstance", "lacks"),
])
def test_a_bad_plugin_is_a_one_line_error(outside_the_path, capsys, name, message):
    assert cli.main(["run", "--domain", name, "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_an_option_the_factory_lacks_is_refused(outside_the_path, capsys):
    assert cli.main(["run", "--domain", PLUGIN, "--size", "3", "--no-progress"]) == 2
    assert "--size does not apply to domain" in capsys.readouterr().err


def test_update_summary_is_bayes_rule():
    d = corridor(6)
    prior = d.initial_summary(None)
    state = d.sample_state(rng.key(0), None).replace(pos=jnp.int32(2))
    moved = d.update_summary(prior, state, 1, 1, None)  # east to cell 3, a draft
    likelihood = np.array([0.1, 0.1, 0.4, 0.9, 0.4, 0.1])
    expected = np.asarray(prior.p_door) * likelihood
    np.testing.assert_allclose(moved.p_door, expected / expected.sum(), rtol=1e-6)
    locked = d.update_summary(moved, state.replace(pos=jnp.int32(3)), 2, 0, None)
    rest = np.asarray(moved.p_door) * (np.arange(6) != 3)
    np.testing.assert_allclose(locked.p_door, rest / rest.sum(), rtol=1e-6)


def test_a_particle_whose_door_opened_contradicts_a_locked_door():
    d = corridor()
    at_door = d.sample_state(rng.key(0), None).replace(pos=jnp.int32(3), door=jnp.int32(3))
    opened, obs, reward, done = d.step(rng.key(1), at_door, 2, None)
    assert bool(done) and int(obs) == 1 and float(reward) == 20.0
    assert float(d.obs_likelihood(opened, 2, 0, None)) == 0.0
    again = d.step(rng.key(2), opened, 1, None)  # absorbing
    assert float(again[2]) == 0.0 and int(again[0].pos) == 3


def test_the_rule_file_compiles_and_agrees_with_clingo():
    d = corridor()
    compiled = compile_rules(RULES, d.signature, d.num_actions)
    report = verify_rules(compiled, d.signature, random_contexts(d.signature, 200, seed=0))
    assert report.ok, report.text(d.action_names)
    start = d.features(d.initial_summary(None), d.sample_state(rng.key(0), None), None)
    assert np.asarray(compiled.mask(start)).tolist() == [False, True, False]  # east


def test_run_plans_the_plugin_with_its_rules(outside_the_path, tmp_path, capsys):
    out = tmp_path / "run.json"
    argv = ["run", "--domain", PLUGIN, "--length", "6", "--sims", "32", "--episodes", "2",
            "--tree-knowledge", "rules", "--rules", RULES, "--workers", "1",
            "--no-progress", "--json", str(out)]
    assert cli.main(argv) == 0
    summary = json.loads(out.read_text())
    assert summary["domain"] == "corridor" and summary["domain_params"] == {"length": 6}
    assert summary["episodes"] == 2 and summary["config"]["rules"] == RULES
    assert all(-40 < r <= 20 for r in summary["discounted_returns"])
    assert "corridor" in capsys.readouterr().out


def test_a_sweep_config_names_the_plugin_domain(outside_the_path, tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(f'[domain]\nname = "{PLUGIN}"\nlength = 6\n[run]\nepisodes = 2\n'
                    f'[rules]\ncorridor = "{RULES}"\n[grid]\nsims = [32]\n'
                    'knowledge = ["rules:corridor"]\n')
    sweep = sweeps.load(str(path))
    (cell,) = sweep.cells()
    assert cell.settings["domain"] == PLUGIN and cell.settings["length"] == 6
    assert sweeps.domain_of(sweep, cell.settings) == corridor(6)
    out = str(tmp_path / "c.csv")
    assert sweeps.run(sweep, out, progress=False).ran == 1  # the run test's executable
    (row,) = sweeps.read_results(out).rows
    assert len(json.loads(row["discounted_returns"])) == 2


def test_the_step_by_step_example_runs(capsys):
    sys.path.insert(0, REPO)
    try:
        from examples import step_by_step
    finally:
        sys.path.remove(REPO)
    traced = planner.plan._cache_size(), planner.update_belief._cache_size()
    total = step_by_step.main(["--sims", "16", "--steps", "3"])
    out = capsys.readouterr().out
    assert "step  2:" in out and f"discounted return {total:.3f}" in out
    # one trace each for the whole loop: a step-by-step loop pays compilation once
    assert planner.plan._cache_size() == traced[0] + 1
    assert planner.update_belief._cache_size() == traced[1] + 1
