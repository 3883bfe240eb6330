import numpy as np
import pytest

from pomcp_jax.traces import FORMAT, VERSION, Traces, load_traces, save_traces


def _traces(n_episodes=2, steps=3, domain="battery"):
    s = n_episodes * steps
    meta = {"format": FORMAT, "version": VERSION, "domain": domain,
            "domain_params": {"length": 35}, "signature": None, "runs": [{"seed": 0}]}
    return Traces(
        meta,
        {"run": np.zeros(n_episodes, np.int32), "index": np.arange(n_episodes, dtype=np.int32),
         "discounted_return": np.arange(n_episodes, dtype=float),
         "undiscounted_return": np.arange(n_episodes, dtype=float),
         "steps": np.full(n_episodes, steps, np.int32)},
        {"episode": np.repeat(np.arange(n_episodes), steps).astype(np.int32),
         "t": np.tile(np.arange(steps), n_episodes).astype(np.int32),
         "action": np.ones(s, np.int32), "observation": np.zeros(s, np.int32),
         "reward": np.zeros(s, np.float32)},
        {"dist_next": np.arange(s, dtype=np.int32)}, {"pos": np.arange(s, dtype=np.int32)})


def test_round_trip_and_append(tmp_path):
    path = tmp_path / "t.npz"
    save_traces(_traces(), path)
    save_traces(_traces(3), path, append=True)
    t = load_traces(path)
    assert t.num_episodes == 5 and t.num_steps == 15
    assert t.episodes["run"].tolist() == [0, 0, 1, 1, 1]
    assert t.steps["episode"].max() == 4
    assert len(t.meta["runs"]) == 2


def test_append_other_domain_is_an_error_and_keeps_the_file(tmp_path):
    path = tmp_path / "t.npz"
    save_traces(_traces(), path)
    other = _traces()
    other.meta["domain_params"] = {"length": 50}
    with pytest.raises(ValueError, match="domain_params"):
        save_traces(other, path, append=True)
    assert load_traces(path).num_episodes == 2


@pytest.mark.parametrize("damage", ["truncate", "garbage", "foreign", "version"])
def test_bad_files_raise_one_line_value_errors(tmp_path, damage):
    path = tmp_path / "t.npz"
    save_traces(_traces(), path)
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"not a zip at all")
    elif damage == "foreign":
        np.savez(path, x=np.zeros(3))
    else:
        t = _traces()
        t.meta["version"] = 99
        save_traces(t, path)
    with pytest.raises(ValueError) as info:
        load_traces(path)
    message = str(info.value)
    assert str(path) in message and "\n" not in message


def test_verify_checks_every_distinct_context_of_a_trace_file(tmp_path, capsys):
    import domains
    from pomcp_jax import cli
    from pomcp_jax.asp import random_contexts
    from pomcp_jax.traces import trace_contexts

    sig = domains.make("battery", length=35).signature
    t = _traces(2, 20)
    feats = random_contexts(sig, 40, seed=4)
    feats = {k: np.concatenate([v[:30], v[:10]]) for k, v in feats.items()}  # 10 repeats
    path = tmp_path / "t.npz"
    save_traces(Traces(t.meta, t.episodes, t.steps, feats, t.states), path)
    assert len(trace_contexts(path, sig, "battery")["dist_next"]) == 30
    code = cli.main(["verify", "rules/battery_paper.lp", "--domain", "battery", "--length",
                     "35", "--traces", str(path), "--random", "0"])
    out = capsys.readouterr().out
    assert code == 0 and "distinct trace contexts: 30" in out and "contexts checked: 30" in out
    with pytest.raises(ValueError, match="holds battery"):
        trace_contexts(path, sig, "rocksample")
