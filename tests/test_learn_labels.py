"""The RockSample labeller (`pomcp_jax.learn.labels`) on a hand-written trace whose labels
are known: which grounding each step executed, `target(R)`, and where `exit` begins."""

import numpy as np

import domains
from domains.rocksample import CHECK, EAST, NORTH, SAMPLE
from pomcp_jax.learn.labels import NO_GROUNDING, NOT_TAKEN, rocksample_labels
from pomcp_jax.traces import Traces

# RockSample(5, 2), one episode: east towards rock 0, check rock 1, sample rock 0 (the agent
# is on it), then north and east after the last sample, the last east from x = 4 leaving.
ACTIONS = [EAST, CHECK + 1, SAMPLE, NORTH, EAST, EAST]
X = [2, 3, 3, 3, 3, 4]
DIST0 = [1, 0, 0, 1, 2, 3]  # rock 0 at (3, y): reached after the first step


def trace(actions=ACTIONS, x=X, dist0=DIST0) -> Traces:
    s = len(actions)
    dist = np.stack([dist0, [4] * s], axis=1)
    sampled = np.zeros((s, 2), bool)
    sampled[3:, 0] = True  # after the sample
    return Traces(
        meta={"domain": "rocksample", "domain_params": {"size": 5, "rocks": 2}},
        episodes={"steps": np.array([s], np.int32)},
        steps={"episode": np.zeros(s, np.int32), "t": np.arange(s, dtype=np.int32),
               "action": np.array(actions, np.int32)},
        features={"dist": dist, "sampled": sampled},
        states={"pos": np.stack([x, [0] * s], axis=1)})


def test_rocksample_labels_ground_each_step_and_name_the_target():
    sig = domains.make("rocksample", size=5, rocks=2).signature
    labels = rocksample_labels(trace(), sig)
    e = labels.executed
    n, o = NOT_TAKEN, 0
    assert list(e["sample"]) == [n, n, 0, n, n, n]
    assert list(e["check"]) == [n, 1, n, n, n, n]
    assert list(e["north"]) == [n, n, n, o, n, n]
    # target(0) until the step that samples it; no target after the last sample
    assert labels.derived["target"].tolist() == [[True, False]] * 3 + [[False, False]] * 3


def test_rocksample_exit_is_every_east_after_the_last_sample():
    """Before it east is a move (towards the target); after it, the way out: the step from
    x = 4 that leaves the grid and the east steps before it. Counting only the last step as
    exit (the labeller's earlier reading) fails here."""
    sig = domains.make("rocksample", size=5, rocks=2).signature
    e = rocksample_labels(trace(), sig).executed
    n, o = NOT_TAKEN, 0
    assert list(e["east"]) == [o, n, n, n, n, n]
    assert list(e["exit"]) == [n, n, n, n, o, o]


def test_rocksample_sample_on_an_empty_cell_has_no_grounding():
    sig = domains.make("rocksample", size=5, rocks=2).signature
    e = rocksample_labels(trace(dist0=[1, 1, 1, 1, 2, 3]), sig).executed
    assert e["sample"][2] == NO_GROUNDING
    # nothing sampled: no target anywhere, so every east is on the way out
    assert list(e["exit"]) == [0, NOT_TAKEN, NOT_TAKEN, NOT_TAKEN, 0, 0]
