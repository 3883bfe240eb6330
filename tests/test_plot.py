"""Figures and paired statistics from small results files (written by fake sweeps)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from pomcp_jax import cli, plot, stats
from pomcp_jax import sweep as sweeps

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PNG = b"\x89PNG"


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch):
    monkeypatch.chdir(REPO)


def fake_returns(cell):
    """Legal returns i + seed; rules = legal + 2 on every episode (a known paired gain)."""
    s = cell.settings
    n = s["episodes"]
    gain = 0.0 if s["knowledge"] == "legal" else 2.0
    x = s.get("sims") or s.get("size")
    returns = [10.0 + i + s["seed"] + gain + 0.001 * x for i in range(n)]
    return {"n": n, "discounted_return_mean": float(np.mean(returns)),
            "discounted_returns": returns, "undiscounted_returns": returns,
            "steps": [1] * n}


def results_file(tmp_path, grid: str, extra: str = "", name: str = "r"):
    config = tmp_path / f"{name}.toml"
    config.write_text('[sweep]\nname = "fig"\nfigure = "test figure"\n'
                      '[domain]\nname = "rocksample"\nrocks = 2\n' + extra
                      + '[run]\nepisodes = 5\n[rules]\npaper = "rules/rocksample_paper.lp"\n'
                      + "[grid]\n" + grid)
    out = str(tmp_path / f"{name}.csv")
    sweeps.run(sweeps.load(str(config)), out, runner=lambda c, ctx: fake_returns(c),
               progress=False)
    return out


SIMS_GRID = ('seed = [0, 1]\nsims = [256, 1024, 4096]\n'
             'knowledge = ["legal", "rules:paper"]\n')


def test_a_plot_is_drawn_from_a_small_results_file(tmp_path):
    out = results_file(tmp_path, SIMS_GRID, extra="size = 5\n")
    for ci in (False, True):
        png = str(tmp_path / f"fig{ci}.png")
        assert plot.draw(out, png, ci=ci) == png
        with open(png, "rb") as f:
            assert f.read(4) == PNG


def test_points_pool_the_seeds_and_error_bars_are_std_or_ci(tmp_path):
    rows, meta = plot.load(results_file(tmp_path, SIMS_GRID, extra="size = 5\n"))
    assert plot.choose_x(rows, meta) == "sims"
    legal, rules = plot.return_series(rows, "sims")
    assert (legal.label, rules.label) == ("legal", "rules:paper")
    p = legal.points[0]
    samples = np.array([10.0 + i + s + 0.256 for s in (0, 1) for i in range(5)])
    assert p.n == 10 and p.center == pytest.approx(samples.mean())
    assert p.high - p.center == pytest.approx(samples.std(ddof=1))
    (c,) = plot.return_series(rows, "sims", ci=True)[0].points[:1]
    assert c.high - c.center == pytest.approx(stats.Z95 * samples.std(ddof=1) / np.sqrt(10))


def test_growth_uses_paired_differences(tmp_path):
    out = results_file(tmp_path, 'size = [6, 8]\nseed = [0]\n'
                                 'knowledge = ["legal", "rules:paper"]\n',
                       extra="", name="g")
    rows, _ = plot.load(out)
    (series,) = plot.growth_series(rows, "size", "legal")
    for point in series.points:
        legal_mean = 10.0 + 2.0 + 0.001 * 4096  # mean of i over 0..4 is 2; sims 4096
        assert point.center == pytest.approx(100 * 2.0 / legal_mean)
        assert point.std == pytest.approx(0.0, abs=1e-9)  # the gain is the same every episode
    png = str(tmp_path / "g.png")
    plot.draw(out, png, y="growth")
    assert os.path.getsize(png) > 0
    assert "+2.00 (+2.00, +2.00)" in plot.table(rows, "size")


def test_learn_sweeps_plot_both_panels(tmp_path):
    config = tmp_path / "l.toml"
    config.write_text('[sweep]\nname = "rob"\nkind = "learn"\n[domain]\nname = "battery"\n'
                      '[grid]\nfraction = [0.25, 0.5, 1.0]\nseed = [0, 1]\n')
    out = str(tmp_path / "l.csv")

    def fake_learn(cell, context):
        f = cell.settings["fraction"]
        return {"examples": int(100 * f), "uncovered_pct": 30 - 10 * f,
                "distance": 1 - f, "metrics": {}}

    sweeps.run(sweeps.load(str(config)), out, runner=fake_learn, progress=False)
    rows, _ = plot.load(out)
    (series,) = plot.learn_series(rows, "fraction", "distance")
    assert [p.center for p in series.points] == pytest.approx([0.75, 0.5, 0.0])
    png = str(tmp_path / "l.png")
    plot.draw(out, png)
    with open(png, "rb") as f:
        assert f.read(4) == PNG
    # --table: per fraction the two seeds, each metric's mean ± sample std
    lines = plot.learn_table(rows, "fraction").splitlines()
    assert lines[2] == "| 0.25 | all | 2 | 27.50 ± 0.00 | 0.75 ± 0.00 |"
    assert lines[-1] == "| 1 | all | 2 | 20.00 ± 0.00 | 0.00 ± 0.00 |"


def test_the_plot_command_writes_the_figure_and_errors_are_one_line(tmp_path, capsys):
    out = results_file(tmp_path, SIMS_GRID, extra="size = 5\n")
    png = str(tmp_path / "cli.png")
    assert cli.main(["plot", out, "--out", png, "--ci", "--table"]) == 0
    assert os.path.getsize(png) > 0 and "paired diff" in capsys.readouterr().out
    assert cli.main(["plot", str(tmp_path / "none.csv"), "--out", png]) == 2
    assert cli.main(["plot", out, "--out", png, "--y", "growth", "--baseline", "pure"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "not found" in err[0] and "baseline knowledge 'pure'" in err[1]


def test_training_episodes_are_read_from_the_rule_sets_recipes(tmp_path):
    # The data-efficiency study: rule sets that differ only in their traces' episodes, and
    # legal knowledge, which the figure shows as a flat line paired at every x.
    config = tmp_path / "d.toml"
    config.write_text(
        '[sweep]\nname = "data"\nfigure = "data"\n[domain]\nname = "rocksample"\nrocks = 2\n'
        'size = 5\n[planner]\nsims = 64\n[run]\nepisodes = 5\n[rules]\n'
        'e10 = { traces = { sims = 64, episodes = 10, seed = 1 } }\n'
        'e30 = { traces = { sims = 64, episodes = 30, seed = 1 } }\n'
        '[grid]\nseed = [0]\nknowledge = ["legal", "rules:e10", "rules:e30"]\n'
        '[plot]\nx = "training_episodes"\n')
    out = str(tmp_path / "d.csv")
    sweeps.run(sweeps.load(str(config)), out, runner=lambda c, ctx: fake_returns(c),
               progress=False)
    rows, meta = plot.load(out)
    x = plot.choose_x(rows, meta)
    placed = plot.on_axis(rows, meta, x)
    legal, rules = plot.return_series(placed, x)
    assert (legal.label, rules.label) == ("legal", "rules")
    assert [p.x for p in rules.points] == [p.x for p in legal.points] == [10.0, 30.0]
    table = plot.table(placed, x)
    assert "| 30 | rules | 5 |" in table and "+2.00 (+2.00, +2.00)" in table
    png = str(tmp_path / "d.png")
    assert plot.draw(out, png) == png
    with pytest.raises(ValueError, match="learning recipe with traces.episodes"):
        plot.on_axis(rows, {}, x)
