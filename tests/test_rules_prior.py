"""Rules as the UCT prior, end to end: the compiled engine and clingo steer identically."""

from __future__ import annotations

import numpy as np
import pytest

import domains
from pomcp_jax.config import PlannerConfig, RulePrior
from pomcp_jax.evaluate import evaluate

ROCKS = domains.make("rocksample", layout="paper-12x4")
BATTERY = domains.make("battery", length=12)


def _episodes(domain, rules: str, engine: str):
    prior = RulePrior.from_file(rules, domain.signature, domain.num_actions, engine)
    config = PlannerConfig(num_simulations=32, tree_knowledge="rules", rules=prior)
    return evaluate(domain, config, seed=3, episodes=1, progress=False).results


def test_compiled_rules_and_clingo_give_identical_episodes_rocksample():
    compiled = _episodes(ROCKS, "rules/rocksample_paper.lp", "compiled")
    clingo = _episodes(ROCKS, "rules/rocksample_paper.lp", "clingo")
    np.testing.assert_array_equal(compiled.actions, clingo.actions)
    np.testing.assert_array_equal(compiled.discounted_return, clingo.discounted_return)


@pytest.mark.slow
def test_compiled_rules_and_clingo_give_identical_episodes_battery():
    compiled = _episodes(BATTERY, "rules/battery_paper.lp", "compiled")
    clingo = _episodes(BATTERY, "rules/battery_paper.lp", "clingo")
    np.testing.assert_array_equal(compiled.actions, clingo.actions)


def test_a_rewritten_rule_file_is_read_again(tmp_path):
    path = tmp_path / "r.lp"
    path.write_text("advance.\n")
    first = RulePrior.from_file(str(path), BATTERY.signature, BATTERY.num_actions)
    assert RulePrior.from_file(str(path), BATTERY.signature, BATTERY.num_actions) is first
    path.write_text("check.\nadvance.\n")  # another size, so another stamp on any clock
    again = RulePrior.from_file(str(path), BATTERY.signature, BATTERY.num_actions)
    assert again is not first
    features = {"guess": np.full(11, 100), "dist_next": np.array(2),
                "at_station": np.array(False)}
    assert np.asarray(first(features)).tolist() == [False, True, False]
    assert np.asarray(again(features)).tolist() == [True, True, False]
