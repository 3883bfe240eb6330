"""Multi-process runs (JAX's multi-process runtime, coordinator on localhost): the episodes
shared between processes and gathered back give one process's results, episode for episode."""

from __future__ import annotations

import json

import pytest

from pomcp_jax import cli
from pomcp_jax.commands._common import _without_option
from pomcp_jax.distributed import process_slice

RUN = ["run", "--domain", "rocksample", "--size", "5", "--rocks", "2", "--sims", "64",
       "--seed", "3", "--no-progress"]


@pytest.mark.parametrize("episodes,count", [(1, 1), (7, 2), (10, 3), (5, 5), (50, 8)])
def test_process_slices_cover_the_episodes_in_order(episodes, count):
    slices = [process_slice(episodes, i, count) for i in range(count)]
    played = [e for first, size in slices for e in range(first, first + size)]
    assert played == list(range(episodes))
    sizes = [size for _, size in slices]
    assert max(sizes) - min(sizes) <= 1


def test_two_local_processes_play_the_episodes_of_one(tmp_path):
    one, two = tmp_path / "one.json", tmp_path / "two.json"
    # 7 episodes: process 0 plays 4 and process 1 plays 3, so the gather must drop padding
    assert cli.main([*RUN, "--episodes", "7", "--workers", "1", "--json", str(one)]) == 0
    assert cli.main([*RUN, "--episodes", "7", "--processes", "2", "--json", str(two)]) == 0
    a, b = json.loads(one.read_text()), json.loads(two.read_text())
    assert b["processes"] == 2 and a["processes"] == 1
    assert b["discounted_returns"] == a["discounted_returns"]
    assert b["steps_total"] == a["steps_total"]
    assert b["episodes"] == 7


@pytest.mark.parametrize("extra,message", [
    (["--episodes", "2", "--processes", "3"], "cannot be shared by 3 processes"),
    (["--coordinator", "localhost:1"], "needs --num-processes and --process-id"),
    (["--coordinator", "nohost", "--num-processes", "2", "--process-id", "0"],
     "expected HOST:PORT"),
    (["--coordinator", "localhost:1", "--num-processes", "2", "--process-id", "2"],
     "--process-id must be in 0..1"),
    (["--processes", "2", "--coordinator", "localhost:1"], "not both"),
])
def test_impossible_process_options_are_refused(extra, message, capsys):
    assert cli.main([*RUN, *extra]) == 2
    assert message in capsys.readouterr().err


def test_the_launcher_drops_only_the_processes_option():
    assert _without_option(["run", "--processes", "2", "--seed", "1"], "--processes") == [
        "run", "--seed", "1"]
    assert _without_option(["run", "--processes=2"], "--processes") == ["run"]


SWEEP = """
[sweep]
name = "d"
[domain]
name = "rocksample"
size = 5
rocks = 2
[run]
episodes = 3
[rules]
learned = { traces = { sims = 32, episodes = 4, seed = 9 }, learn = { select = "above_mean" } }
[grid]
seed = [0]
sims = [16]
knowledge = ["legal", "rules:learned"]
"""


def _rows(path):
    import csv

    with open(path) as f:
        return {r["cell"]: (r["discounted_returns"], r["steps"]) for r in csv.DictReader(f)}


def _rules(folder):
    """The rules (not the comments, which hold timings) of every learned rule file."""
    return [[line for line in p.read_text().splitlines() if not line.startswith("%")]
            for p in sorted((folder / "d.work" / "rules").iterdir())]


def test_a_sweep_over_two_processes_writes_the_rows_of_one(tmp_path, capfd):
    config = tmp_path / "d.toml"
    config.write_text(SWEEP)
    one, two = tmp_path / "one" / "d.csv", tmp_path / "two" / "d.csv"
    # the learned cell makes a trace file and a rule file: process 0's, shared
    assert cli.main(["sweep", str(config), "--out", str(one), "--workers", "1",
                     "--no-progress"]) == 0
    assert cli.main(["sweep", str(config), "--out", str(two), "--processes", "2",
                     "--no-progress"]) == 0
    assert _rows(two) == _rows(one) and len(_rows(one)) == 2
    with open(two) as f:
        assert len(f.readlines()) == 3  # the header and one row per cell, written once
    assert _rules(tmp_path / "two") == _rules(tmp_path / "one") != []
    capfd.readouterr()
    assert cli.main(["sweep", str(config), "--out", str(two), "--processes", "2",
                     "--no-progress"]) == 0  # resumes: process 0 says what is done
    assert "0 cells run, 2 already there" in capfd.readouterr().out
