"""Sweeps: config validation, stable cell ids, resume after a kill, refusal of mixed rows."""

from __future__ import annotations

import glob
import json
import os
import random
from pathlib import Path

import numpy as np
import pytest

from pomcp_jax import cli, traces
from pomcp_jax import sweep as sweeps
from pomcp_jax.sweep import identity, study

CONFIG = """
[sweep]
name = "t"
[domain]
name = "rocksample"
size = 5
rocks = 2
[run]
episodes = {episodes}
[rules]
paper = "rules/rocksample_paper.lp"
[grid]
seed = [0, 1]
sims = [16, 32, 64]
knowledge = ["legal", "rules:paper"]
[quick]
run = {{ episodes = 2 }}
grid = {{ sims = [16] }}
"""

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch):
    monkeypatch.chdir(REPO)  # rule paths in configs are relative to the repository root


def write_config(tmp_path, text=None, episodes=3, name="t.toml"):
    path = tmp_path / name
    path.write_text(text if text is not None else CONFIG.format(episodes=episodes))
    return str(path)


def fake_metrics(cell):
    """Deterministic numbers derived from the cell, so a rerun row equals the first one."""
    n = cell.settings["episodes"]
    base = cell.settings["sims"] / 16 + (cell.settings["knowledge"] != "legal")
    returns = [base + i + cell.settings["seed"] for i in range(n)]
    return {"n": n, "discounted_return_mean": sum(returns) / n,
            "discounted_returns": returns, "undiscounted_returns": returns,
            "steps": [1] * n}


class Killed(Exception):
    pass


def killing_runner(after: int):
    """A runner that 'dies' (raises) when asked for cell number `after` (0-based)."""
    count = {"n": 0}

    def runner(cell, context):
        if count["n"] == after:
            raise Killed
        count["n"] += 1
        return fake_metrics(cell)
    return runner


def rows_of(out):
    return sweeps.read_results(out).rows


def test_resume_after_kills_at_random_points_loses_and_duplicates_no_cell(tmp_path):
    sweep = sweeps.load(write_config(tmp_path))
    expected = {c.id: c for c in sweep.cells()}
    assert len(expected) == 12
    rnd = random.Random(7)
    for trial in range(6):
        out = str(tmp_path / f"r{trial}.csv")
        while True:
            try:
                sweeps.run(sweep, out, runner=killing_runner(rnd.randrange(0, 5)),
                           progress=False)
                break
            except Killed:
                pass
            data = Path(out).read_bytes()
            if rnd.random() < 0.5 and data.count(b"\n") > 1:
                # A torn write: the last row lost its tail (the cell must be run again).
                last = data.rfind(b"\n", 0, len(data) - 1) + 1
                cut = rnd.randrange(last + 1, len(data) - 1)
                Path(out).write_bytes(data[:cut])
            else:
                # A kill in the middle of writing the next row.
                line = sweeps.format_line(sweep.columns, {"cell": "x" * 16, "sweep": "t"})
                with open(out, "ab") as f:
                    f.write(line.encode()[:rnd.randrange(1, len(line) - 1)])
        rows = rows_of(out)
        ids = [r["cell"] for r in rows]
        assert len(ids) == len(set(ids)) == 12
        assert set(ids) == set(expected)
        for row in rows:
            want = fake_metrics(expected[row["cell"]])
            assert json.loads(row["discounted_returns"]) == want["discounted_returns"]
        assert Path(out).read_bytes().endswith(b"\n")


def test_restart_of_a_finished_sweep_runs_nothing(tmp_path):
    sweep = sweeps.load(write_config(tmp_path))
    out = str(tmp_path / "r.csv")
    first = sweeps.run(sweep, out, runner=lambda c, ctx: fake_metrics(c), progress=False)
    again = sweeps.run(sweep, out, runner=killing_runner(0), progress=False)
    assert (first.ran, again.ran, again.skipped) == (12, 0, 12)


def test_partial_last_line_is_dropped_and_cut_from_the_file(tmp_path):
    sweep = sweeps.load(write_config(tmp_path))
    out = str(tmp_path / "r.csv")
    with pytest.raises(Killed):
        sweeps.run(sweep, out, runner=killing_runner(3), progress=False)
    with open(out, "a") as f:
        f.write("0123456789abcdef,t,rocksa")
    results = sweeps.read_results(out)
    assert results.repaired and len(results.rows) == 3
    sweeps.read_results(out, repair=True)
    assert Path(out).read_text().endswith("\n") and len(rows_of(out)) == 3


def test_a_damaged_line_before_the_last_is_an_error(tmp_path):
    sweep = sweeps.load(write_config(tmp_path))
    out = str(tmp_path / "r.csv")
    with pytest.raises(Killed):
        sweeps.run(sweep, out, runner=killing_runner(3), progress=False)
    lines = Path(out).read_text().splitlines(keepends=True)
    lines[2] = "broken,row\n"
    Path(out).write_text("".join(lines))
    with pytest.raises(ValueError, match="line 3 is damaged"):
        sweeps.run(sweep, out, runner=killing_runner(99), progress=False)


def test_a_changed_config_is_refused_with_one_line_naming_the_change(tmp_path):
    out = str(tmp_path / "r.csv")
    sweeps.run(sweeps.load(write_config(tmp_path, episodes=3)), out,
               runner=lambda c, ctx: fake_metrics(c), progress=False)
    changed = sweeps.load(write_config(tmp_path, episodes=4, name="u.toml"))
    with pytest.raises(ValueError) as error:
        sweeps.run(changed, out, runner=lambda c, ctx: fake_metrics(c), progress=False)
    text = str(error.value)
    assert "\n" not in text and "episodes: 3 -> 4" in text
    quick = sweeps.load(write_config(tmp_path, episodes=3), quick=True)
    with pytest.raises(ValueError, match="another configuration"):
        sweeps.run(quick, out, runner=lambda c, ctx: fake_metrics(c), progress=False)


def test_another_domain_in_the_same_file_is_refused(tmp_path):
    out = str(tmp_path / "r.csv")
    sweeps.run(sweeps.load(write_config(tmp_path)), out,
               runner=lambda c, ctx: fake_metrics(c), progress=False)
    battery = write_config(tmp_path, name="b.toml", text=(
        '[domain]\nname = "battery"\n[grid]\nsims = [16]\n'))
    with pytest.raises(ValueError, match="other columns"):
        sweeps.run(sweeps.load(battery), out, runner=lambda c, ctx: fake_metrics(c),
                   progress=False)


def test_growing_the_grid_keeps_the_finished_cells(tmp_path):
    out = str(tmp_path / "r.csv")
    small = sweeps.load(write_config(tmp_path))
    sweeps.run(small, out, runner=lambda c, ctx: fake_metrics(c), progress=False)
    grown = CONFIG.format(episodes=3).replace("[16, 32, 64]", "[16, 32, 64, 128]")
    report = sweeps.run(sweeps.load(write_config(tmp_path, grown, name="g.toml")), out,
                        runner=lambda c, ctx: fake_metrics(c), progress=False)
    assert (report.skipped, report.ran) == (12, 4)


def test_adding_a_rule_set_keeps_the_finished_cells_and_changing_one_is_refused(tmp_path):
    out = str(tmp_path / "r.csv")
    fake = {"runner": lambda c, ctx: fake_metrics(c), "progress": False}
    (tmp_path / "other.lp").write_text("sample(R) :- guess(R,V), V >= 90, dist(R,D), D <= 0.\n")
    sweeps.run(sweeps.load(write_config(tmp_path)), out, **fake)
    added = CONFIG.format(episodes=3).replace(
        'paper = "rules/rocksample_paper.lp"',
        'paper = "rules/rocksample_paper.lp"\nother = "other.lp"').replace(
        '"rules:paper"]', '"rules:paper", "rules:other"]')
    report = sweeps.run(sweeps.load(write_config(tmp_path, added, name="a.toml")), out, **fake)
    assert (report.skipped, report.ran) == (12, 6)
    # the first config again (rule set `other` dropped): every cell is finished
    report = sweeps.run(sweeps.load(write_config(tmp_path)), out, **fake)
    assert (report.skipped, report.ran) == (12, 0)
    changed = added.replace('paper = "rules/rocksample_paper.lp"', 'paper = "other.lp"')
    with pytest.raises(ValueError, match="another configuration [(]rules paper: ") as error:
        sweeps.run(sweeps.load(write_config(tmp_path, changed, name="c.toml")), out, **fake)
    assert "\n" not in str(error.value)


def test_a_row_whose_fingerprint_was_altered_is_refused(tmp_path):
    out = tmp_path / "r.csv"
    fake = {"runner": lambda c, ctx: fake_metrics(c), "progress": False}
    sweep = sweeps.load(write_config(tmp_path))
    sweeps.run(sweep, str(out), **fake)
    out.write_text(out.read_text().replace(sweep.fingerprint, "0" * 64, 1))
    with pytest.raises(ValueError, match="another configuration [(]fingerprint differs[)]"):
        sweeps.run(sweep, str(out), **fake)


LEARNED = CONFIG.replace(
    'paper = "rules/rocksample_paper.lp"',
    'paper = "rules/rocksample_paper.lp"\n'
    'learned = {{ traces = {{ sims = 16, episodes = 2 }}, learn = {{ select = "all" }} }}').replace(
    '"rules:paper"]', '"rules:paper", "rules:learned"]')


def test_a_new_learner_version_runs_the_learned_cells_again_and_keeps_the_others(
        tmp_path, monkeypatch):
    out = str(tmp_path / "r.csv")
    fake = {"runner": lambda c, ctx: fake_metrics(c), "progress": False}
    config = write_config(tmp_path, LEARNED.format(episodes=3))
    first = sweeps.run(sweeps.load(config), out, **fake)
    assert first.ran == 18
    before = {r["cell"]: r for r in rows_of(out)}
    learned_ids = {c for c, r in before.items() if r["rules"] == "learned"}
    assert {r["rules_id"].split(":")[0] for r in before.values() if r["rules"] == "learned"} \
        == {f"learn@{sweeps.schema.version.LEARNER_VERSION}"}
    monkeypatch.setattr(sweeps.schema.version, "LEARNER_VERSION",
                        sweeps.schema.version.LEARNER_VERSION + 1)
    lines = []
    report = sweeps.run(sweeps.load(config), out, log=lines.append, **fake)
    assert (report.skipped, report.ran) == (12, 6)  # legal and paper kept, learned again
    assert "6 rows of rules learned by an older learner moved to" in lines[0]
    after = {r["cell"]: r for r in rows_of(out)}
    assert set(after) == (set(before) - learned_ids) | {c.id for c in sweeps.load(config).cells()}
    assert not learned_ids & set(after)
    aside = sweeps.read_results(sweeps.superseded_path(out))
    assert aside.cells == learned_ids and aside.rows[0] == before[aside.rows[0]["cell"]]
    assert sweeps.run(sweeps.load(config), out, **fake).ran == 0  # resumes as usual


def test_rows_of_the_learner_before_versions_are_set_aside_and_a_learn_sweep_entirely(
        tmp_path):
    out = str(tmp_path / "r.csv")
    fake = {"runner": lambda c, ctx: fake_metrics(c), "progress": False}
    config = write_config(tmp_path, LEARNED.format(episodes=3))
    sweeps.run(sweeps.load(config), out, **fake)
    out_path = Path(out)
    version = sweeps.schema.version.LEARNER_VERSION
    out_path.write_text(out_path.read_text().replace(f"learn@{version}:", "learn:"))  # old form
    assert sweeps.set_aside_superseded(out) == 6 and len(rows_of(out)) == 12
    learn = write_config(tmp_path, '[sweep]\nname = "rob"\nkind = "learn"\n[domain]\n'
                         'name = "battery"\n[traces]\nsims = 16\nepisodes = 2\n'
                         '[grid]\nfraction = [0.5, 1.0]\n', name="l.toml")
    learn_out = str(tmp_path / "l.csv")
    sweeps.run(sweeps.load(learn), learn_out, runner=lambda c, ctx: {"examples": 1},
               progress=False)
    learn_path = Path(learn_out)
    learn_path.write_text(learn_path.read_text().replace(f'""learner"":{version},', ""))
    assert sweeps.set_aside_superseded(learn_out) == 2 and not rows_of(learn_out)


def test_cell_ids_are_stable_across_grid_order_and_number_spelling(tmp_path):
    a = sweeps.load(write_config(tmp_path))
    reordered = (CONFIG.format(episodes=3)
                 .replace('knowledge = ["legal", "rules:paper"]',
                          'knowledge = ["rules:paper", "legal"]')
                 .replace("[run]", "[planner]\nprior_count = 10\n[run]"))
    b = sweeps.load(write_config(tmp_path, reordered, name="b.toml"))
    assert {c.id for c in a.cells()} == {c.id for c in b.cells()}
    assert a.fingerprint == b.fingerprint


def test_only_runs_a_subset_under_the_same_ids(tmp_path):
    sweep = sweeps.load(write_config(tmp_path))
    out = str(tmp_path / "r.csv")
    sweeps.run(sweep, out, runner=lambda c, ctx: fake_metrics(c), progress=False,
               only=sweeps.parse_only(["knowledge=legal", "sims=16,32"]))
    assert {r["knowledge"] for r in rows_of(out)} == {"legal"} and len(rows_of(out)) == 4
    report = sweeps.run(sweep, out, runner=lambda c, ctx: fake_metrics(c), progress=False)
    assert (report.skipped, report.ran) == (4, 8)


def test_a_second_sweep_on_the_same_file_is_refused(tmp_path):
    sweep = sweeps.load(write_config(tmp_path))
    out = str(tmp_path / "r.csv")

    def nested(cell, context):
        with pytest.raises(ValueError, match="another sweep is writing"):
            sweeps.run(sweep, out, runner=killing_runner(0), progress=False)
        raise Killed

    with pytest.raises(Killed):
        sweeps.run(sweep, out, runner=nested, progress=False)


BAD_CONFIGS = {
    "unknown key": ('[domain]\nname = "battery"\nlenght = 3\n[grid]\nsims = [4]\n',
                    "unknown option of domain 'battery' 'lenght'"),
    "unknown table": ('[domain]\nname = "battery"\n[gird]\nsims = [4]\n', "unknown table"),
    "bad knowledge": ('[domain]\nname = "battery"\n[grid]\nknowledge = ["clever"]\n',
                      "unknown knowledge 'clever'"),
    "missing rule set": ('[domain]\nname = "battery"\n[grid]\nknowledge = ["rules:x"]\n',
                         "names no rule set"),
    "empty grid": ('[domain]\nname = "battery"\n[grid]\n', "empty grid"),
    "empty axis": ('[domain]\nname = "battery"\n[grid]\nsims = []\n', "non-empty list"),
    "axis and fixed": (('[domain]\nname = "battery"\n[planner]\nsims = 4\n[grid]\n'
                       'sims = [4]\n'), "both a grid axis and a fixed setting"),
    "bad domain": ('[domain]\nname = "chess"\n[grid]\nsims = [4]\n', "[domain] name"),
    "bad toml": ('[domain\n', "not valid TOML"),
    "no quick": ('[domain]\nname = "battery"\n[grid]\nsims = [4]\n', "no [quick] preset"),
    "bad selection": (('[sweep]\nkind = "learn"\n[domain]\nname = "battery"\n[grid]\n'
                      'select = ["best"]\n'), "unknown selection"),
    "missing rules file": (('[domain]\nname = "battery"\n[rules]\nx = "nope.lp"\n[grid]\n'
                           'sims = [4]\n'), "rules file not found"),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_config_errors_are_one_line(tmp_path, capsys, case):
    text, message = BAD_CONFIGS[case]
    path = write_config(tmp_path, text)
    argv = ["sweep", path, "--out", str(tmp_path / "o.csv"), "--list"]
    if case == "no quick":
        argv.append("--quick")
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and path in err


def test_incompatible_existing_file_is_one_line_from_the_cli(tmp_path, capsys):
    out = str(tmp_path / "r.csv")
    sweeps.run(sweeps.load(write_config(tmp_path, episodes=3)), out,
               runner=lambda c, ctx: fake_metrics(c), progress=False)
    path = write_config(tmp_path, episodes=5, name="u.toml")
    assert cli.main(["sweep", path, "--out", out, "--no-progress"]) == 2
    errors = [ln for ln in capsys.readouterr().err.splitlines() if "error" in ln]
    assert len(errors) == 1 and "another configuration (episodes: 3 -> 5)" in errors[0]


SWEEP_CONFIGS = sorted(c for pattern in ("*.toml", "medium/*.toml")
                       for c in glob.glob(os.path.join(REPO, "experiments", pattern))
                       if study.parts(c) is None)


@pytest.mark.parametrize("config", SWEEP_CONFIGS)
def test_every_experiment_config_and_its_quick_preset_load(config):
    full, quick = sweeps.load(config), sweeps.load(config, quick=True)
    assert full.name == os.path.splitext(os.path.basename(config))[0]
    assert 0 < len(quick.cells()) <= 8 < len(full.cells())
    # as in the paper; medium presets have fewer, ablations more (tighter intervals)
    if full.kind == "evaluate" and "medium" not in config and not full.figure.startswith(
            "Ablation"):
        assert {c.settings["episodes"] for c in full.cells()} == {50}


def test_a_trace_file_made_by_another_sweep_beside_it_is_reused(tmp_path, monkeypatch):
    made = []

    def fake_record(domain, config, path, **options):  # stands in for the trace writer
        made.append("trace")
        Path(path).write_text("traces")

    monkeypatch.setattr(traces, "record", fake_record)
    recipe = {"domain": "tiger", "options": {}, "sims": 4, "episodes": 2, "seed": 0,
              "knowledge": "legal"}
    first = sweeps.trace_file(recipe, str(tmp_path / "a.work"), 1)
    again = sweeps.trace_file(recipe, str(tmp_path / "b.work"), 1)
    other = sweeps.trace_file({**recipe, "seed": 1}, str(tmp_path / "b.work"), 1)
    assert again == first and other != first and made == ["trace", "trace"]


def test_a_learned_rule_file_is_reused_only_by_the_learner_version_that_made_it(
        tmp_path, monkeypatch):
    from pomcp_jax.learn import rule_file

    learned = []
    monkeypatch.setattr(traces, "record", lambda d, c, path, **o: Path(path).write_text("t"))
    monkeypatch.setattr(rule_file, "learn_rule_file",
                        lambda t, out, *a, **k: learned.append(Path(out).write_text("x.")))
    recipe = {"traces": {**sweeps.schema.TRACE_DEFAULTS, "sims": 4, "episodes": 2}, "learn": {}}
    workdir = str(tmp_path / "a.work")
    first = sweeps.learned_rules(recipe, "tiger", {}, workdir, 1)
    assert sweeps.learned_rules(recipe, "tiger", {}, workdir, 1) == first and len(learned) == 1
    monkeypatch.setattr(sweeps.schema.version, "LEARNER_VERSION",
                        sweeps.schema.version.LEARNER_VERSION + 1)
    assert sweeps.learned_rules(recipe, "tiger", {}, workdir, 1) != first and len(learned) == 2


def test_fewer_episodes_of_a_recorded_recipe_are_cut_from_its_file_as_played(
        tmp_path, monkeypatch):
    """A recipe recorded for 3 episodes serves the same recipe for 2 without playing: the
    cut equals a recording of 2 episodes array for array (episode i's keys do not depend
    on how many are played), and says where it came from."""
    recipe = {"domain": "rocksample", "options": {"size": 5, "rocks": 2}, "sims": 8,
              "episodes": 3, "seed": 4, "knowledge": "legal"}
    sweeps.trace_file(recipe, str(tmp_path / "a.work"), 1)
    played, record = [], traces.record
    monkeypatch.setattr(traces, "record",
                        lambda *args, **options: played.append(1) or record(*args, **options))
    two = {**recipe, "episodes": 2}
    cut = traces.load_traces(sweeps.trace_file(two, str(tmp_path / "b.work"), 1))
    assert played == []
    alone = traces.load_traces(sweeps.trace_file(two, str(tmp_path / "c" / "d.work"), 1))
    assert played == [1] and cut.num_episodes == 2 and cut.num_steps == alone.num_steps
    for group in ("episodes", "steps", "features", "states"):
        ours, theirs = getattr(cut, group), getattr(alone, group)
        assert ours.keys() == theirs.keys()
        for k in ours:
            np.testing.assert_array_equal(ours[k], theirs[k], err_msg=f"{group}/{k}")
    assert cut.meta["runs"][0]["taken_from"] == "the first 2 of 3 episodes"
    with pytest.raises(ValueError, match="cannot take the first 3 episodes"):
        cut.first_episodes(3)
    # more episodes than any file holds are played
    sweeps.trace_file({**recipe, "episodes": 4}, str(tmp_path / "b.work"), 1)
    assert played == [1, 1]


def test_one_real_cell_end_to_end(tmp_path):
    """The default runner: a real `evaluate` of a tiny Tiger cell, its row and its returns."""
    path = write_config(tmp_path, '[domain]\nname = "tiger"\n[run]\nepisodes = 2\n'
                                  '[planner]\nmax_depth = 5\n[grid]\nsims = [4]\n')
    out = str(tmp_path / "r.csv")
    report = sweeps.run(sweeps.load(path), out, progress=False)
    (row,) = rows_of(out)
    assert report.ran == 1 and row["n"] == "2" and row["sims"] == "4"
    returns = json.loads(row["discounted_returns"])
    assert len(returns) == 2
    assert float(row["discounted_return_mean"]) == pytest.approx(sum(returns) / 2, abs=1e-4)
    assert json.loads(row["versions"])["jax"]


# every results file in docs/data made by a sweep config of experiments/ (the others, e.g.
# rocksample_size_visits.csv, were made under configs that no longer exist)
SHIPPED_RESULTS = sorted(
    (name, config) for name in (os.path.splitext(os.path.basename(p))[0]
                                for p in glob.glob(os.path.join(REPO, "docs", "data", "*.csv")))
    for config in (f"experiments/{name}.toml", f"experiments/medium/{name}.toml")
    if os.path.exists(os.path.join(REPO, config)))


@pytest.mark.parametrize(("name", "config"), SHIPPED_RESULTS)
def test_the_shipped_results_files_resume_under_their_configs(name, config):
    """docs/data holds rows written under these configs: the same columns, fingerprint and
    cell ids, so a rerun skips their cells (ids and fingerprints are the stored data), but
    those of rules learned by an older learner, which a rerun sets aside and runs again."""
    sweep = sweeps.load(config)
    path = f"docs/data/{name}.csv"
    results = sweeps.read_results(path)
    stale = {r["cell"] for r in sweeps.superseded(results)}
    kept = sweeps.Results(results.header, tuple(r for r in results.rows
                                                 if r["cell"] not in stale))
    sweeps.check_compatible(path, kept, sweep)
    assert results.header == sweep.columns
    assert kept.cells and kept.cells <= {c.id for c in sweep.cells()}


def test_learn_tables_become_the_learner_options_of_the_command_line():
    default = sweeps.learn_options(sweeps.LEARN_DEFAULTS)
    assert (default.select, default.conflict_limit, default.time_limit) == ("above-mean",
                                                                           20000, 300.0)
    assert default.fraction == 1.0 and default.seed == 0 and default.budget is None
    part = sweeps.learn_options({"select": "below_mean", "fraction": 0.5, "seed": 2,
                                 "extra": ["--penalty", "0", "--strategy", "bb"]})
    assert (part.select, part.fraction, part.seed) == ("below-mean", 0.5, 2)
    assert (part.penalty, part.strategy) == (0, "bb")


@pytest.mark.parametrize("extra, message", [
    (["--penalty"], "pairs"), (["--frobnicate", "1"], "unknown option '--frobnicate'"),
    (["--penalty", "x"], "--penalty takes a int"), (["--strategy", "z"], "--strategy"),
    (["--prove", "milp"], "--prove must be one of bounds, lp")])
def test_a_bad_learn_extra_is_refused_when_the_config_loads(tmp_path, extra, message):
    text = (CONFIG.format(episodes=3).replace("[grid]", f"[learn]\nextra = {extra!r}\n[grid]")
            .replace("'", '"'))
    with pytest.raises(ValueError, match=message):
        sweeps.load(write_config(tmp_path, text))


def test_a_rule_files_identity_ignores_comments_and_spacing_but_not_rules():
    base = 'east :- target(R). % the exit\nsample(R) :- dist(R,0), guess(R,"% 90").\n'
    annotated = '%* why these rules *%\neast   :-  target(R).\n\n% a note\n' \
                'sample(R) :- dist(R,0), guess(R,"% 90"). % kept\n'
    assert identity.rules_identity(base) == identity.rules_identity(annotated)
    assert identity.rules_identity(base) != identity.rules_identity(base.replace("% 90", "%90"))
    assert identity.rules_identity(base) != identity.rules_identity(base.replace("0)", "1)"))
    assert identity.rules_identity(base) != identity.rules_identity(base, (("n", 4),))
