"""The command line as a user meets it: help for every command, one-line errors."""

from __future__ import annotations

import pytest

from pomcp_jax import cli


def _commands():
    parser = cli.build_parser()
    return sorted(parser._subparsers._group_actions[0].choices)


def test_top_level_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["--help"])
    assert stop.value.code == 0
    out = capsys.readouterr().out
    for name in ("run", "compare", "domains", "verify", "compile"):
        assert name in out


@pytest.mark.parametrize("command", _commands())
def test_every_command_has_help(command, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main([command, "--help"])
    assert stop.value.code == 0
    assert "usage: pomcp-jax " + command in capsys.readouterr().out


def test_version_prints_the_package_version(capsys):
    from pomcp_jax import __version__

    with pytest.raises(SystemExit) as done:
        cli.main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.strip() == f"pomcp-jax {__version__}"


def test_domains_lists_every_domain(capsys):
    assert cli.main(["domains"]) == 0
    out = capsys.readouterr().out
    assert "rocksample:" in out and "battery:" in out and "tiger:" in out


@pytest.mark.parametrize("argv, message", [
    (["run", "--domain", "rocksample", "--sims", "0"], "--sims must be >= 1"),
    (["run", "--domain", "rocksample", "--particles", "0"], "particles must be >= 1"),
    (["run", "--domain", "rocksample", "--tree-knowledge", "rules"], "needs a rules function"),
    (["run", "--domain", "rocksample", "--layout", "nowhere"], "nowhere"),
    (["run", "--domain", "rocksample", "--size", "3", "--rocks", "20"], "rocks"),
    (["run", "--domain", "battery", "--length", "0"], "length"),
    (["run", "--domain", "battery", "--size", "5"], "--size does not apply"),
    (["run", "--domain", "rocksample", "--rules", "rules/rocksample_paper.lp"],
     "--rules needs --tree-knowledge rules"),
    (["run", "--domain", "rocksample", "--tree-knowledge", "rules", "--rules", "missing.lp"],
     "rules file not found"),
    (["run", "--domain", "tiger", "--episodes", "0"], "episodes must be >= 1"),
    (["run", "--domain", "tiger", "--sim-batch", "0"], "--sim-batch must be >= 1"),
    (["compare", "--sims", "64", "--sim-batch", "3"], "must divide the simulations"),
])
def test_impossible_options_are_one_line_errors(argv, message, capsys):
    assert cli.main(argv + ["--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_shipped_rule_files_resolve_from_any_directory(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = ["verify", "rules/battery_paper.lp", "--domain", "battery", "--random", "20"]
    assert cli.main(argv) == 0
    assert "disagreements: 0" in capsys.readouterr().out
    assert cli.main(["verify", "rules/missing.lp", "--domain", "battery"]) == 2
    assert "rules/missing.lp: cannot read rule file" in capsys.readouterr().err


def test_the_executable_turns_the_compilation_cache_on(tmp_path, monkeypatch, capsys):
    import jax

    before = jax.config.jax_compilation_cache_dir
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr("sys.argv", ["pomcp-jax", "domains"])
    try:
        assert cli.entry() == 0
        assert jax.config.jax_compilation_cache_dir == str(tmp_path)
    finally:
        jax.config.update("jax_compilation_cache_dir", before)
    assert "rocksample:" in capsys.readouterr().out


def test_explain_replays_episode_k_of_a_run(capsys, tmp_path):
    """`explain --first-episode K` plays the instance that episode K of `run` played."""
    import json

    common = ["--domain", "battery", "--length", "6", "--sims", "16", "--seed", "3",
              "--tree-knowledge", "rules", "--rules", "rules/battery_paper.lp",
              "--no-progress", "--workers", "1", "--no-verify"]
    report = tmp_path / "run.json"
    assert cli.main(["run", *common, "--episodes", "3", "--json", str(report)]) == 0
    returns = json.loads(report.read_text())["discounted_returns"]
    capsys.readouterr()
    assert cli.main(["explain", *common, "--first-episode", "2"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert header.startswith(f"episode 2: discounted return {returns[2]:.2f},")
    assert cli.main(["explain", *common, "--first-episode", "-1"]) == 2
