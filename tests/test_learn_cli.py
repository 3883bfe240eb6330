"""`pomcp-jax trace` -> `pomcp-jax learn` end to end, with the options and the JSON keys the
robustness sweep (`pomcp_jax.sweep.learn_cell`) relies on."""

import json

import pytest

from pomcp_jax import cli


@pytest.mark.slow
def test_trace_then_learn_a_fraction_writes_the_sweep_report(tmp_path):
    traces, out = tmp_path / "t.npz", tmp_path / "l.lp"
    assert cli.main(["trace", "--domain", "battery", "--length", "12", "--sims", "64",
                     "--episodes", "6", "--workers", "1", "--no-progress", "--out",
                     str(traces)]) == 0
    argv = ["learn", "--domain", "battery", "--length", "12", "--traces", str(traces),
            "--out", str(out), "--fraction", "0.5", "--seed", "1", "--time-limit", "2"]
    assert cli.main(argv + ["--reference", "rules/battery_paper.lp", "--json",
                            str(tmp_path / "r.json"), "--export-ilasp",
                            str(tmp_path / "ilasp")]) == 0
    report = json.loads((tmp_path / "r.json").read_text())
    for key in ("examples_raw", "uncovered_fraction", "distance_normalized", "seconds"):
        assert key in report
    for head, h in report["heads"].items():
        assert h["bound"] <= h["cost"] and h["optimal"] == (h["bound"] == h["cost"])
        assert (tmp_path / "ilasp" / f"{head}.las").read_text().count("#pos(") > 0
    assert report["info"]["fraction"] == 0.5 and out.read_text().startswith("% Rules")
    assert cli.main(["verify", str(out), "--domain", "battery", "--length", "12",
                     "--traces", str(traces), "--random", "20"]) == 0
