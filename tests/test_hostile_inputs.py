"""Rule files from the wild and bad inputs: each works, or is one line naming the culprit.

Every CLI case asserts the exit status, that stderr is one line naming the file or the flag,
and that there is no traceback; the API cases assert the exception and its message.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import textwrap
import tomllib

import numpy as np
import pytest

import domains
from pomcp_jax import cli, plot
from pomcp_jax.asp import AspError, check_before_planning, compile_rules, parse_text
from pomcp_jax.asp import verify as verify_module
from pomcp_jax.config import PlannerConfig, RulePrior

EVALUATE = importlib.import_module("pomcp_jax.evaluate")  # the module (the package's
# attribute of that name is the function)
REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROCKS = ["--domain", "rocksample", "--size", "12", "--rocks", "4"]
ROCKSAMPLE = domains.make("rocksample", size=12, rocks=4)
BATTERY = domains.make("battery", length=20)
# Written the way published policy files are: constants from the host, `#program base.`,
# conditional #external declarations, one action atom per rock, #show leaving one out.
WILD = """\
#program base.
rock(0..num_rocks-1).
pct(0;10;20;30;40;50;60;70;80;90;100).
#external guess(R,V) : rock(R), pct(V).
#external sampled(R) : rock(R).
sample(R) :- rock(R), guess(R,V), V >= 70, not sampled(R).
check(R) :- rock(R), guess(R,V), 30 <= V, V <= 60, not sampled(R).
unsure(R) :- check(R).
east :- unsure(_).
#show sample/1.
#show check/1.
"""


def _no_planning(*args, **kwargs):
    raise ValueError("planned")


def one_line_error(capsys, code, *names, preamble: bool = False) -> str:
    """The error line; with `preamble` the command may have said what it starts first."""
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == 2, (captured.out, err)
    assert "Traceback" not in err, err
    if preamble:
        err = err.splitlines()[-1]
    assert len(err.splitlines()) == 1 and err.startswith("pomcp-jax"), err
    for name in names:
        assert name in err, (name, err)
    return err


def write(tmp_path, name: str, content: str | bytes):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return str(path)


# ---- rule files as people write them ---------------------------------------------------


def test_constants_supplied_from_outside_are_taken_as_clingos_c(tmp_path, capsys):
    path = write(tmp_path, "wild.lp", WILD)
    err = one_line_error(capsys, cli.main(["compile", path, *ROCKS]), path, "num_rocks",
                         "--const num_rocks=VALUE")
    assert err.startswith("pomcp-jax compile: error:")
    assert cli.main(["verify", path, *ROCKS, "--const", "num_rocks=4", "--random",
                     "300"]) == 0
    assert "disagreements: 0" in capsys.readouterr().out
    wild = compile_rules(path, ROCKSAMPLE.signature, consts={"num_rocks": 4})
    assert dict(wild.program.consts) == {"num_rocks": 4}


def test_const_overrides_the_files_own_const_and_bad_values_are_one_line(tmp_path, capsys):
    path = write(tmp_path, "c.lp", "#const k=70. sample(R) :- guess(R,V), V >= k.")
    ctx = {"guess": np.array([80, 0, 0, 0])}
    sig = ROCKSAMPLE.signature
    full = {p.name: np.zeros(4, np.int32 if p.value else bool) for p in sig.features}
    full["num_sampled"] = np.int32(0)
    full.update(ctx)
    assert compile_rules(path, sig).mask(full, xp=np)[4]
    assert not compile_rules(path, sig, consts={"k": 90}).mask(full, xp=np)[4]
    one_line_error(capsys, cli.main(["verify", path, *ROCKS, "--const", "k"]), "--const k",
                   "NAME=VALUE")
    one_line_error(capsys, cli.main(["verify", path, *ROCKS, "--const", "K=3"]), "'K'")
    marked = write(tmp_path, "o.lp", "#const k=70. [override] sample(R) :- guess(R,V), V >= k.")
    one_line_error(capsys, cli.main(["compile", marked, *ROCKS, "--const", "k=1"]), marked,
                   "[override]")


def test_const_without_a_rule_file_is_one_line(capsys):
    one_line_error(capsys, cli.main(["run", "--domain", "tiger", "--const", "n=1"]),
                   "--const", "--rules")


def test_rule_prior_api_takes_consts_and_pickles_them(tmp_path):
    import pickle

    path = write(tmp_path, "wild.lp", WILD)
    prior = RulePrior.from_file(path, ROCKSAMPLE.signature, ROCKSAMPLE.num_actions,
                                consts={"num_rocks": 4})
    again = pickle.loads(pickle.dumps(prior))
    assert again._recipe[4] == (("num_rocks", 4),)
    with pytest.raises(AspError, match="num_rocks"):
        RulePrior.from_file(path, ROCKSAMPLE.signature, ROCKSAMPLE.num_actions)


def test_show_leaving_out_an_action_atom_is_what_verify_and_run_use(tmp_path, capsys):
    path = write(tmp_path, "wild.lp", WILD)
    compiled = compile_rules(path, ROCKSAMPLE.signature, consts={"num_rocks": 4})
    assert {k[0] for k, _, _ in compiled.actions} == {"sample", "check"}  # east not shown
    check_before_planning(compiled)  # the pre-planning check passes: clingo agrees


def test_pools_in_facts_are_read_as_clingo_reads_them():
    program = parse_text("pct(0;10;20). east :- guess(R,V), pct(V), V > 5.")
    assert [r.head.args[0].value for r in program.rules[:3]] == [0, 10, 20]
    compiled = compile_rules(program, ROCKSAMPLE.signature)
    assert compiled.actions[0][0] == ("east", 0)


def test_include_resolves_against_the_including_file_from_any_directory(tmp_path, capsys,
                                                                        monkeypatch):
    (tmp_path / "sub").mkdir()
    write(tmp_path, "sub/part.lp", "sample(R) :- guess(R,V), V >= 70.\n")
    main = write(tmp_path, "sub/main.lp", '#include "part.lp".\n')
    monkeypatch.chdir(REPO)
    assert cli.main(["verify", main, *ROCKS, "--random", "100"]) == 0
    assert "disagreements: 0" in capsys.readouterr().out
    missing = write(tmp_path, "sub/missing.lp", 'east.\n#include "nowhere.lp".\n')
    one_line_error(capsys, cli.main(["compile", missing, *ROCKS]), f"{missing}:2",
                   "nowhere.lp")


def test_included_files_clingo_would_abort_on_are_refused_naming_them(tmp_path, capsys):
    bom = write(tmp_path, "bom.lp", "\ufeffeast.\n")
    top = write(tmp_path, "top.lp", '#include "bom.lp".\n')
    one_line_error(capsys, cli.main(["compile", top, *ROCKS]), bom, "byte order mark")
    accent = write(tmp_path, "accent.lp", "east :- pré.\n")
    top = write(tmp_path, "top2.lp", '#include "accent.lp".\n')
    one_line_error(capsys, cli.main(["compile", top, *ROCKS]), f"{accent}:1", "non-ASCII")
    loop = write(tmp_path, "loop.lp", '#include "loop.lp".\neast.\n')
    assert cli.main(["compile", loop, *ROCKS]) == 0  # clingo includes a file once


def test_utf8_bom_is_read_and_non_ascii_code_is_one_line(tmp_path, capsys):
    bom = write(tmp_path, "bom.lp", "\ufeffsample(R) :- guess(R,V), V >= 70. % é ok\n")
    assert cli.main(["compile", bom, *ROCKS]) == 0
    capsys.readouterr()
    bad = write(tmp_path, "accent.lp", "east.\nsample(R) :- guess(R,V), V >= 70, pré(R).\n")
    one_line_error(capsys, cli.main(["compile", bad, *ROCKS]), f"{bad}:2", "non-ASCII")


def test_binary_file_and_directory_are_one_line_naming_them(tmp_path, capsys):
    binary = write(tmp_path, "blob.lp", bytes(range(256)))
    one_line_error(capsys, cli.main(["verify", binary, *ROCKS]), binary, "binary")
    latin = write(tmp_path, "latin.lp", b"east.\n% caf\xe9\n")
    one_line_error(capsys, cli.main(["verify", latin, *ROCKS]), f"{latin}:2", "UTF-8")
    one_line_error(capsys, cli.main(["compile", str(tmp_path), *ROCKS]), str(tmp_path),
                   "directory")


def test_integers_beyond_32_bits_are_refused_not_wrapped(tmp_path, capsys):
    big = write(tmp_path, "big.lp", "east.\nsample(R) :- guess(R,V), V >= 1000000000000.\n")
    one_line_error(capsys, cli.main(["compile", big, *ROCKS]), f"{big}:2", "1000000000000",
                   "32-bit")
    product = write(tmp_path, "product.lp", "sample(R) :- guess(R,V), V >= 100000*100000.\n")
    one_line_error(capsys, cli.main(["compile", product, *ROCKS]), f"{product}:1",
                   "32-bit")


def test_an_empty_rule_file_warns_on_compile_and_verify_and_cannot_plan(tmp_path, capsys):
    empty = write(tmp_path, "empty.lp", "% nothing yet\n")
    for command in ("compile", "verify"):
        assert cli.main([command, empty, *ROCKS, *(["--random", "10"] if command == "verify"
                                                    else [])]) == 0
        err = capsys.readouterr().err
        assert f"warning: {empty}: the rules suggest no action" in err
    code = cli.main(["run", *ROCKS, "--tree-knowledge", "rules", "--rules", empty,
                     "--no-progress"])
    one_line_error(capsys, code, empty, "suggest no action")


@pytest.mark.slow  # about 20 s on an idle core; its time is benchmarks/verify.py's figure
def test_a_50000_rule_file_verifies_500_contexts(tmp_path, capsys):
    lines = []
    for i in range(50_000):
        k = (i * 7) % 100
        lines.append(f"sample(R) :- guess(R,V), V >= {k}, not sampled(R)." if i % 2 else
                     f"check(R) :- guess(R,V), V <= {k}, dist(R,{i % 5}).")
    path = write(tmp_path, "huge.lp", "\n".join(lines) + "\n")
    code = cli.main(["verify", path, *ROCKS, "--random", "500"])
    captured = capsys.readouterr()
    assert code == 0 and "disagreements: 0" in captured.out
    assert "verify: 250/500 contexts checked" in captured.err
    assert "verify: 500/500 contexts checked" in captured.err


def test_planning_refuses_rules_clingo_disagrees_with_naming_a_context(monkeypatch, capsys):
    RulePrior._from_file.cache_clear()  # a prior verified by an earlier test is memoized
    monkeypatch.setattr(verify_module.ClingoEngine, "__call__",
                        lambda self, one: np.zeros(self.num_actions, bool))
    planned = []

    def fake_evaluate(*args, **kwargs):
        planned.append(True)
        raise ValueError("planned")

    monkeypatch.setattr(EVALUATE, "evaluate", fake_evaluate)
    argv = ["--domain", "battery", "--length", "20", "--tree-knowledge", "rules", "--rules",
            "rules/battery_paper.lp", "--no-progress", "--sims", "8", "--episodes", "1"]
    for command in ("run", "explain"):
        err = one_line_error(capsys, cli.main([command, *argv]), "rules/battery_paper.lp",
                             "disagrees with clingo", "--no-verify")
        assert "guess(0," in err and not planned  # the context is named; nothing planned
    cmp = ["compare", "--domain", "battery", "--length", "20", "--no-progress"]
    one_line_error(capsys, cli.main(cmp), "disagrees with clingo")
    assert cli.main(["run", *argv, "--no-verify", "--seed", "1"]) == 2
    assert "planned" in capsys.readouterr().err and planned  # --no-verify goes on to plan


def test_the_pre_planning_check_passes_the_shipped_files():
    # Its time per file is a figure of benchmarks/verify.py.
    for path, domain in (("rules/rocksample_paper.lp", domains.make("rocksample",
                                                                    layout="paper-12x4")),
                         ("rules/battery_authors.lp", domains.make("battery", length=75))):
        check_before_planning(compile_rules(path, domain.signature, domain.num_actions))


def test_rule_paths_resolve_alike_for_every_command(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(EVALUATE, "evaluate", _no_planning)
    assert cli.main(["verify", "rules/battery_authors.lp", "--domain", "battery",
                     "--random", "20"]) == 0
    capsys.readouterr()
    code = cli.main(["run", "--domain", "battery", "--tree-knowledge", "rules", "--rules",
                     "rules/battery_authors.lp", "--no-progress"])
    one_line_error(capsys, code, "planned")  # found and verified; it got as far as planning


# ---- bad inputs on the command line ------------------------------------------------------


@pytest.mark.parametrize("extra, names", [
    (["--exploration", "nan"], ["--exploration", "finite"]),
    (["--exploration", "inf"], ["--exploration", "finite"]),
    (["--prior-value", "nan"], ["--prior-value", "finite"]),
    (["--seed", "-1"], ["--seed", "between 0 and"]),
    (["--seed", str(2**32)], ["--seed"]),
    (["--workers", "0"], ["--workers", ">= 1"]),
    (["--episodes", "0"], ["--episodes"]),
    (["--batch", "0"], ["--batch"]),
    (["--lanes", "0"], ["--lanes"]),
    (["--max-depth", "0"], ["--max-depth"]),
])
def test_bad_numbers_are_one_line_naming_the_flag(extra, names, capsys):
    one_line_error(capsys, cli.main(["run", "--domain", "tiger", "--no-progress", *extra]),
                   *names)


@pytest.mark.parametrize("argv, names", [
    (["run", "--domain", "tiger", "--seed", "abc"], ["--seed", "invalid int value"]),
    (["run", "--domain", "tiger", "--bogus"], ["--bogus"]),
    (["run", "--domain", "chess"], ["--domain", "chess"]),
])
def test_option_syntax_errors_are_one_line_too(argv, names, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(argv)
    one_line_error(capsys, stop.value.code, *names, "--help")


def test_a_configuration_too_big_for_memory_is_refused_with_the_figure(monkeypatch, capsys):
    monkeypatch.setattr(EVALUATE, "evaluate", _no_planning)  # refused before any planning
    err = one_line_error(capsys, cli.main(["run", "--domain", "rocksample", "--size",
                                           "100000", "--rocks", "4", "--no-progress"]),
                         "GB", "100,000 x 100,000")
    assert "needs at least" in err


def test_one_particle_runs_with_a_warning(monkeypatch, capsys):
    monkeypatch.setattr(EVALUATE, "evaluate", _no_planning)
    cli.main(["run", "--domain", "tiger", "--particles", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert "warning: --particles 1" in err and "planned" in err


@pytest.mark.parametrize("command", [["run", "--domain", "tiger"],
                                     ["compare", "--domain", "battery"]])
def test_bad_json_paths_are_refused_before_any_work(command, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(EVALUATE, "evaluate", _no_planning)  # an error naming --json first
    one_line_error(capsys, cli.main([*command, "--json", str(tmp_path), "--no-progress"]),
                   "--json", str(tmp_path), "directory")
    blocker = write(tmp_path, "file", "x")
    one_line_error(capsys, cli.main([*command, "--json", f"{blocker}/out.json",
                                     "--no-progress"]), "--json", "not a directory")


def test_sweep_and_trace_outputs_are_checked_first(tmp_path, capsys):
    one_line_error(capsys, cli.main(["sweep", "experiments/rocksample_particles.toml",
                                     "--quick", "--out", str(tmp_path)]), "--out")
    one_line_error(capsys, cli.main(["trace", "--domain", "battery", "--out", str(tmp_path),
                                     "--no-progress"]), "--out", "directory")


def test_compare_help_states_its_own_default_episodes(capsys):
    with pytest.raises(SystemExit):
        cli.main(["compare", "--help"])
    out = capsys.readouterr().out
    assert "episodes (10)" in out and "episodes (50)" not in out


def test_api_workers_without_main_guard_says_how_to_fix_it(tmp_path):
    script = write(tmp_path, "unguarded.py", textwrap.dedent("""\
        import domains
        from pomcp_jax import PlannerConfig
        from pomcp_jax.evaluate import evaluate
        evaluate(domains.make("tiger"), PlannerConfig(num_simulations=8), seed=0,
                 episodes=2, workers=2, progress=False)
        """))
    env = dict(os.environ, PYTHONPATH=REPO)
    done = subprocess.run([sys.executable, script], check=False, cwd=tmp_path, env=env,
                          timeout=300, capture_output=True, text=True)
    assert done.returncode != 0
    assert 'put the planning code under `if __name__ == "__main__":`' in done.stderr
    # the parent ends on the same advice, not on concurrent.futures' BrokenProcessPool
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("RuntimeError: pomcp-jax: the worker processes died"), last
    assert '`if __name__ == "__main__":`' in last


def test_planner_config_api_refuses_nan_and_inf():
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match="exploration constant must be finite"):
            PlannerConfig(exploration=bad).validate(BATTERY)
        with pytest.raises(ValueError, match="prior count must be finite"):
            PlannerConfig(prior_count=bad).validate(BATTERY)


# ---- plot ---------------------------------------------------------------------------------


def _results(tmp_path, rows: list[list[str]], tail: str = "") -> str:
    header = ["cell", "sweep", "sims", "knowledge", "n", "discounted_returns"]
    text = "\n".join(",".join(r) for r in [header, *rows]) + "\n" + tail
    return write(tmp_path, "r.csv", text)


def test_plot_names_file_line_and_column_of_damaged_values(tmp_path, capsys):
    png = str(tmp_path / "f.png")
    bad_json = _results(tmp_path, [["a", "s", "256", "legal", "2", '"[1.0, 2.0]"'],
                                   ["b", "s", "512", "legal", "2", '"[1.0, x]"']])
    one_line_error(capsys, cli.main(["plot", bad_json, "--out", png]),
                   f"{bad_json}: line 3, column discounted_returns")
    zero = _results(tmp_path, [["a", "s", "0", "legal", "2", '"[1.0, 2.0]"'],
                               ["b", "s", "512", "legal", "2", '"[1.0, 3.0]"']])
    one_line_error(capsys, cli.main(["plot", zero, "--out", png, "--x", "sims"]),
                   f"{zero}: line 2, column sims", "log2")
    one_line_error(capsys, cli.main(["plot", zero, "--out", str(tmp_path)]), "--out",
                   "directory")


def test_plot_says_when_it_leaves_out_an_incomplete_last_line(tmp_path, capsys):
    rows = [["a", "s", "256", "legal", "2", '"[1.0, 2.0]"'],
            ["b", "s", "512", "legal", "2", '"[1.0, 3.0]"']]
    path = _results(tmp_path, rows, tail="c,s,10")
    loaded, _ = plot.load(path)
    assert len(loaded) == 2
    assert "the last line is incomplete" in capsys.readouterr().err


# ---- what the repository carries ---------------------------------------------------------


def test_pipeline_writes_the_config_its_meta_names():
    from pomcp_jax.commands.pipeline import config, to_toml

    for domain in ("rocksample", "battery"):
        raw = config(domain, quick=True)
        assert tomllib.loads(to_toml(raw)) == raw


def test_pipeline_outputs_are_ignored_by_git():
    with open(os.path.join(REPO, ".gitignore")) as f:
        assert "/pipeline/" in f.read().split()


def test_results_docs_state_tigers_default_run_and_the_hand_policy():
    with open(os.path.join(REPO, "docs", "results.md")) as f:
        text = f.read()
    assert "run --domain tiger --sims 4096 --episodes 8 --seed 0" in text
    assert "18.99" in text  # the hand policy's value



def test_sweep_configs_give_rule_files_constants(tmp_path, capsys):
    from pomcp_jax import sweep as sweeps

    rules = write(tmp_path, "wild.lp", WILD)
    config = write(tmp_path, "s.toml", textwrap.dedent(f"""\
        [sweep]
        name = "wild"
        [domain]
        name = "rocksample"
        size = 12
        rocks = 4
        [rules.wild]
        file = "{rules}"
        const = {{num_rocks = 4}}
        [grid]
        knowledge = ["legal", "rules:wild"]
        """))
    sweep = sweeps.load(config)
    assert sweep.rules["wild"].consts == (("num_rocks", 4),)
    prior = RulePrior.from_file(rules, ROCKSAMPLE.signature, ROCKSAMPLE.num_actions,
                                consts=dict(sweep.rules["wild"].consts))
    assert prior.name == f"{rules} -c num_rocks=4"
    text = (tmp_path / "s.toml").read_text()
    bad = write(tmp_path, "b.toml", text.replace("num_rocks = 4", 'num_rocks = "four"'))
    one_line_error(capsys, cli.main(["sweep", bad, "--list"]), "[rules.wild] const")


def test_sweeps_verify_each_rule_file_before_planning_unless_told_not_to(tmp_path,
                                                                       monkeypatch, capsys):
    RulePrior._from_file.cache_clear()
    monkeypatch.setattr(verify_module.ClingoEngine, "__call__",
                        lambda self, one: np.zeros(self.num_actions, bool))
    monkeypatch.setattr(EVALUATE, "evaluate", _no_planning)
    config = write(tmp_path, "s.toml", textwrap.dedent("""\
        [sweep]
        name = "v"
        [domain]
        name = "battery"
        length = 20
        [run]
        episodes = 1
        [rules]
        paper = "rules/battery_paper.lp"
        [grid]
        knowledge = ["rules:paper"]
        """))
    out = str(tmp_path / "v.csv")
    one_line_error(capsys, cli.main(["sweep", config, "--out", out, "--no-progress"]),
                   "disagrees with clingo", preamble=True)
    one_line_error(capsys, cli.main(["sweep", config, "--out", out, "--no-progress",
                                     "--no-verify"]), "planned", preamble=True)
