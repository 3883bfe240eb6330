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
