"""The default rule prior is soft: it cannot drive the planner into a loop of suggested actions.

The paper's pseudo-visits at V = c on every node do (Battery checks until the step limit),
which is what these tests contrast the default against; docs/results.md ("Soft guidance")
has the measured table the default was chosen from.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import domains
from pomcp_jax import PlannerConfig, RulePrior, evaluate

BATTERY = domains.make("battery", length=35)
ROCKS = domains.make("rocksample", layout="paper-12x4")
LEARNED = str(Path(__file__).resolve().parent.parent / "docs/data/rocksample_particles_learned.lp")


def _run(domain, rules: str, sims: int, episodes: int, **prior):
    config = PlannerConfig(num_simulations=sims, tree_knowledge="rules",
                           rules=RulePrior.from_file(rules, domain.signature,
                                                     domain.num_actions), **prior)
    return evaluate(domain, config, seed=0, episodes=episodes, workers=1,
                    progress=False).results


def _longest_check_run(actions: np.ndarray) -> int:
    """The most consecutive checks of one rock in an episode (actions -1 after the end)."""
    best = run = 0
    previous = -1
    for action in actions:
        if action < 0:
            break
        run = (run + 1 if action == previous else 1) if action >= 5 else 0
        previous, best = action, max(best, run)
    return best


def test_default_prior_with_the_papers_battery_rules_reaches_the_goal():
    results = _run(BATTERY, "rules/battery_paper.lp", 512, 6)
    assert (np.asarray(results.steps) < BATTERY.max_steps).all()
    assert np.asarray(results.discounted_return).min() > 0  # every episode reached the goal


def test_papers_pseudo_visits_on_every_node_loop_on_battery():
    # The contrast that makes the test above able to fail: N = 10 at V = c everywhere.
    # Two episodes, not six: each plays all 1,000 steps (six took 87 s of the suite).
    results = _run(BATTERY, "rules/battery_paper.lp", 512, 2, prior_form="visits")
    assert (np.asarray(results.steps) == BATTERY.max_steps).all()


@pytest.mark.parametrize("rules", ["rules/rocksample_paper.lp", LEARNED])
def test_default_prior_does_not_repeat_a_check_on_rocksample(rules):
    results = _run(ROCKS, rules, 512, 4)
    for episode in np.asarray(results.actions):
        assert _longest_check_run(episode) <= 3, episode
    assert (np.asarray(results.steps) < ROCKS.max_steps).all()
