"""Studies: one file naming several sweep configs, each run into its own CSV."""

from __future__ import annotations

import glob
import os

import pytest

from pomcp_jax import cli
from pomcp_jax import sweep as sweeps
from pomcp_jax.sweep import study

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = ('[sweep]\nname = "{name}"\n[domain]\nname = "tiger"\n[run]\nepisodes = 2\n'
        '[planner]\nmax_depth = 4\n[grid]\nsims = [4]\nseed = [{seed}]\n'
        '[quick]\nrun = {{ episodes = 1 }}\n')


def write_study(tmp_path, parts_line='parts = ["a.toml", "b.toml"]'):
    for name, seed in (("a", 0), ("b", 1)):
        (tmp_path / f"{name}.toml").write_text(TINY.format(name=name, seed=seed))
    path = tmp_path / "s.toml"
    path.write_text(f'[study]\nname = "s"\n{parts_line}\n')
    return str(path)


def test_a_sweep_config_is_not_a_study():
    assert study.parts(os.path.join(REPO, "experiments", "rocksample_size.toml")) is None


def test_parts_are_found_next_to_the_study(tmp_path):
    assert study.parts(write_study(tmp_path)) == [str(tmp_path / "a.toml"),
                                                  str(tmp_path / "b.toml")]


BAD = {
    "missing part": ('parts = ["a.toml", "nope.toml"]', "part 'nope.toml' not found"),
    "empty parts": ("parts = []", "non-empty list"),
    "unknown key": ('parts = ["a.toml"]\nseed = 3', "unknown key in [study]: seed"),
    "twice": ('parts = ["a.toml", "./a.toml"]', "listed twice"),
    "other table": ('parts = ["a.toml"]\n[grid]\nsims = [4]', "nothing else"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_malformed_study_is_one_line_from_the_cli(tmp_path, capsys, case):
    line, message = BAD[case]
    path = write_study(tmp_path, line)
    assert cli.main(["sweep", path, "--list"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and path in err


def test_a_study_of_studies_is_refused(tmp_path):
    inner = write_study(tmp_path)
    outer = tmp_path / "outer.toml"
    outer.write_text(f'[study]\nparts = ["{os.path.basename(inner)}"]\n')
    with pytest.raises(ValueError, match="itself a study"):
        study.parts(str(outer))


def test_a_study_runs_each_part_into_its_own_csv_and_resumes(tmp_path, capsys):
    path, out = write_study(tmp_path), str(tmp_path / "results")
    argv = ["sweep", path, "--out", out, "--quick", "--no-progress"]
    assert cli.main(argv) == 0
    for name in ("a", "b"):
        (row,) = sweeps.read_results(os.path.join(out, f"{name}_quick.csv")).rows
        assert row["sweep"] == name and row["n"] == "1"
    capsys.readouterr()
    assert cli.main(argv) == 0
    assert capsys.readouterr().out.count("0 cells run, 1 already there") == 2


def test_a_broken_part_is_refused_before_any_part_runs(tmp_path, capsys):
    path = write_study(tmp_path)
    (tmp_path / "b.toml").write_text('[domain]\nname = "tiger"\n[grid]\nsims = []\n')
    out = tmp_path / "results"
    assert cli.main(["sweep", path, "--out", str(out), "--no-progress"]) == 2
    assert "b.toml" in capsys.readouterr().err and not out.exists()


@pytest.mark.parametrize("config", sorted(glob.glob(os.path.join(REPO, "experiments",
                                                                 "*.toml"))))
def test_every_shipped_study_names_loadable_sweep_configs(config):
    for part in study.parts(config) or []:
        assert sweeps.load(part) and sweeps.load(part, quick=True)
