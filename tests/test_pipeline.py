"""The pipeline's stages run in order and leave their artefacts (cheap fakes for the slow ones)."""

from __future__ import annotations

import os
import shutil

import pytest

from pomcp_jax import cli
from pomcp_jax import sweep as sweeps
from pomcp_jax.asp import verify as asp_verify
from pomcp_jax.asp.verify import verify_file
from pomcp_jax.commands import pipeline
from pomcp_jax.sweep import runner

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch):
    monkeypatch.chdir(REPO)


@pytest.mark.parametrize("domain", sorted(pipeline.DOMAINS))
@pytest.mark.parametrize("quick", [False, True])
def test_the_embedded_configs_are_valid_paired_sweeps(domain, quick):
    sweep = sweeps.from_dict(pipeline.config(domain, quick))
    cells = sweep.cells()
    assert {c.settings["knowledge"] for c in cells} == {"legal", "rules:learned",
                                                          "rules:paper"}
    assert len({(c.settings["seed"], c.settings["first_episode"]) for c in cells}) == 1
    learn = sweep.rules["learned"].recipe["learn"]
    assert learn["select"] == "above_mean"
    # A load-independent limit, so the learned rules are the same on any machine.
    options = sweeps.learn_options(learn)
    assert options.conflict_limit == 20000 and options.budget is None


def test_stages_run_in_order_and_leave_their_artefacts(tmp_path, monkeypatch):
    calls = []

    def fake_trace(recipe, workdir, workers, progress=False):
        calls.append("traces")
        path = os.path.join(workdir, "traces.npz")
        os.makedirs(workdir, exist_ok=True)
        open(path, "w").close()
        return path

    def fake_learn(ruleset, sweep, workdir, workers):
        calls.append("learn")
        path = os.path.join(workdir, "learned.lp")
        shutil.copyfile("rules/rocksample_paper.lp", path)
        return path

    def fake_cell(cell, context):
        calls.append("evaluate")
        n = cell.settings["episodes"]
        bonus = cell.settings["knowledge"] != "legal"
        returns = [float(i + bonus) for i in range(n)]
        return {"n": n, "discounted_returns": returns, "undiscounted_returns": returns,
                "steps": [1] * n, "compile_s": 2.0, "run_s": 3.0, "sims_per_s": 12345.0}

    real_verify = verify_file

    def spy_verify(rules, domain, **options):
        calls.append("verify")
        return real_verify(rules, domain, **options)

    monkeypatch.setattr(sweeps, "trace_file", fake_trace)
    monkeypatch.setattr(sweeps, "rules_path", fake_learn)
    monkeypatch.setattr(runner, "evaluate_cell", fake_cell)
    monkeypatch.setattr(asp_verify, "verify_file", spy_verify)
    monkeypatch.setattr(pipeline, "VERIFY_CONTEXTS", 50)
    out = tmp_path / "p"
    assert cli.main(["pipeline", "--domain", "rocksample", "--quick", "--out", str(out),
                     "--workers", "1", "--no-progress"]) == 0
    assert calls[:3] == ["traces", "learn", "verify"] and calls[3:] == ["evaluate"] * 3
    for name in ("learned.lp", "verify.txt", "results.csv", "plot.png", "report.md"):
        assert (out / name).stat().st_size > 0, name
    report = (out / "report.md").read_text()
    assert "disagreements: 0" in report
    assert "| 512 | legal | 2.0 | 3.0 | 12,345 |" in report and "; total " in report
    assert "+1.00" in report  # the paired difference of the fake returns
