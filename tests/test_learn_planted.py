"""Planted rules: examples labelled by known rules (clingo's answer sets on random contexts,
see learn_helpers) -> the learner recovers those rules at rule distance 0; with a fraction
of the labels flipped it still does, and the flipped examples are exactly the uncovered
ones."""

import pytest
from learn_helpers import missed, planted_examples, signature

from pomcp_jax.learn.distance import distance
from pomcp_jax.learn.learner import learn_head
from pomcp_jax.learn.space import load_bias

PLANTED = {
    "east": "east :- target(R), delta_x(R,D), D >= 1.",
    "exit": "exit :- guess(R,V), V <= 40, not sampled(R), num_sampled(N), N >= 25.",
    "check": "check(R) :- target(R), not sampled(R), guess(R,V), V <= 40.",
    "sample": "sample(R) :- target(R), dist(R,D), D <= 0, not sampled(R), guess(R,V), "
              "V >= 90.",
}
HEADS = {"east": False, "exit": False, "check": True, "sample": True}


@pytest.fixture(scope="module")
def clean():
    return planted_examples("\n".join(PLANTED.values()), HEADS, 1000, seed=5)


@pytest.fixture(scope="module")
def noisy():
    return planted_examples("\n".join(PLANTED.values()), HEADS, 1000, seed=5, flip=0.03)


def _learn_planted(examples, head):
    """Learns `head` and checks it is the planted rule (distance 0); returns (result, bias)."""
    sig = signature()
    bias = load_bias("rules/rocksample.bias", sig)
    h = learn_head(examples, bias, sig, head, HEADS[head], time_limit=20)
    text = "\n".join(r.text for r in h.rules)
    assert distance(text, PLANTED[head])[head]["distance"] == 0, text
    return h, bias


@pytest.mark.parametrize("head", list(PLANTED))
def test_planted_rules_are_recovered_at_distance_zero(clean, head):
    examples, _ = clean
    h, _ = _learn_planted(examples, head)
    assert h.uncovered == 0 and h.optimal


@pytest.mark.parametrize("head", list(PLANTED))
def test_flipped_labels_still_recover_the_rules_and_are_the_uncovered_ones(noisy, head):
    examples, flipped = noisy
    h, bias = _learn_planted(examples, head)
    assert h.uncovered == flipped[head].sum()
    assert (missed(examples, bias, head, HEADS[head], h) == flipped[head]).all()


def test_a_conflict_limit_gives_the_same_result_on_every_run(noisy):
    examples, _ = noisy
    sig = signature()
    bias = load_bias("rules/rocksample.bias", sig)
    runs = [learn_head(examples, bias, sig, "exit", False, time_limit=60, conflicts=30)
            for _ in range(2)]
    assert runs[0].rules == runs[1].rules and runs[0].uncovered == runs[1].uncovered
    assert runs[0].optimal == runs[1].optimal
