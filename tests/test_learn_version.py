"""The learner's version (`pomcp_jax.learn.version`) moves with what it learns.

Sweeps key learned rule sets by the version, so a change that makes the learner return other
rules from the same traces must raise it, or resumed sweeps would count cells of the old
rules as finished. This test pins the rules learned from a shipped trace (the first 30
episodes of RockSample(12,4) at 2^10, seed 31) under the sweeps' options, per version: it
fails on any such change until the version is raised and its rules are pinned here.
"""

import os

from pomcp_jax import sweep as sweeps
from pomcp_jax.learn import LEARNER_VERSION
from pomcp_jax.learn.rule_file import learn_rule_file
from pomcp_jax.sweep.identity import rules_identity

TRACES = os.path.join(os.path.dirname(__file__), "data", "rocksample_12x4_30_episodes.npz")

# version -> `rules_identity` of the rules learned from TRACES (the program, not comments)
PINNED = {2: "fa37285e396abc1d0d92ea5c544068477b4f2290f1a3f880af0fe939befc39fe"}


def test_the_rules_learned_from_the_shipped_trace_are_the_ones_pinned_for_this_version(
        tmp_path):
    out = tmp_path / "learned.lp"
    learned = learn_rule_file(TRACES, str(out), sweeps.learn_options(sweeps.LEARN_DEFAULTS))
    text = out.read_text()
    assert LEARNER_VERSION in PINNED, "pin the rules of the new learner version here"
    assert rules_identity(text) == PINNED[LEARNER_VERSION], (
        "the learner learns other rules than its version did: if that is meant, raise "
        "LEARNER_VERSION (pomcp_jax/learn/version.py) and pin these rules:\n" + text)
    assert f"learner version {LEARNER_VERSION};" in text.splitlines()[0]
    assert learned.report["learner_version"] == LEARNER_VERSION
