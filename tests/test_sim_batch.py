"""Simulations batched within one tree (`PlannerConfig.sim_batch`): K = 1 is sequential POMCP
bit for bit, K > 1 builds a valid tree and still finds known answers."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from planner_helpers import Bandit, root_search

import domains
from pomcp_jax import rng
from pomcp_jax.action_selection import best_action
from pomcp_jax.config import PlannerConfig, RulePrior
from pomcp_jax.episode import run_episodes, sample_instances
from pomcp_jax.tree import UNVISITED, q_values

TIGER = domains.make("tiger")
ROCKS = domains.make("rocksample", layout="paper-12x4")
PAPER_RULES = RulePrior.from_file("rules/rocksample_paper.lp", ROCKS.signature,
                                  ROCKS.num_actions)


def _leaves(tree) -> list[np.ndarray]:
    return [np.asarray(x) for x in jax.tree_util.tree_leaves(tree)]


def test_sim_batch_1_is_the_sequential_search_bit_for_bit():
    # the same config, so the same compiled search: nothing else can run for K = 1
    assert PlannerConfig(sim_batch=1) == PlannerConfig()
    config = PlannerConfig(num_simulations=128)
    for a, b in zip(_leaves(root_search(TIGER, config)),
                    _leaves(root_search(TIGER, dataclasses.replace(config, sim_batch=1))),
                    strict=True):
        np.testing.assert_array_equal(a, b)
    key = rng.key(2)
    instances = sample_instances(TIGER, key, jnp.arange(3))
    a = run_episodes(key, TIGER, instances, PlannerConfig(num_simulations=64),
                     indices=jnp.arange(3))
    b = run_episodes(key, TIGER, instances, PlannerConfig(num_simulations=64, sim_batch=1),
                     indices=jnp.arange(3))
    np.testing.assert_array_equal(a.discounted_return, b.discounted_return)
    np.testing.assert_array_equal(a.actions, b.actions)


def test_batched_tree_is_valid():
    # the rule prior below the root keeps per-node summaries: the path with the most parts
    sims = 128
    config = PlannerConfig(num_simulations=sims, sim_batch=4, tree_knowledge="rules",
                           rules=PAPER_RULES)
    tree = root_search(ROCKS, config)
    nodes = int(tree.num_nodes)
    assert 1 < nodes <= sims + 1
    # every simulation is backed up once: the root's visits count them all (PUCT and legal
    # knowledge keep no pseudo-visits), and no pending descent is left in the counts
    assert int(tree.node_visits[0]) == sims and float(tree.visits[0].sum()) == sims
    visits, node_visits = np.asarray(tree.visits), np.asarray(tree.node_visits)
    np.testing.assert_array_equal(visits.sum(axis=1), node_visits)
    children = np.asarray(tree.children).ravel()
    linked = children[children != UNVISITED]
    assert len(linked) == len(set(linked)) == nodes - 1  # no node written twice
    assert set(linked) == set(range(1, nodes))
    assert np.isfinite(np.asarray(tree.return_sum)).all()
    assert (visits[nodes:] == 0).all() and (node_visits[nodes:] == 0).all()


def test_the_virtual_loss_spreads_one_batch_over_the_arms():
    # without it the 4 descents of one batch see the same tree and draw their arm alone
    tree = root_search(Bandit(), PlannerConfig(num_simulations=4, sim_batch=4))
    np.testing.assert_array_equal(np.asarray(tree.visits[0]), [1.0, 1.0, 1.0, 1.0])


def test_a_batched_search_finds_the_best_arm():
    bandit = Bandit()
    tree = root_search(bandit, PlannerConfig(num_simulations=400, sim_batch=8))
    assert int(best_action(rng.key(0), tree, jnp.ones(4, bool))) == 2
    np.testing.assert_allclose(np.asarray(q_values(tree, 0)), bandit.payout, atol=0.35)


@pytest.mark.slow
def test_battery_episode_reaches_the_goal_with_batched_simulations():
    battery = domains.make("battery", length=10)
    key = rng.key(0)
    out = run_episodes(key, battery, sample_instances(battery, key, jnp.arange(2)),
                       PlannerConfig(num_simulations=128, sim_batch=8))
    assert bool(jnp.all(out.discounted_return > 80))


@pytest.mark.parametrize("batch, message", [(0, "sim batch must be >= 1"),
                                            (3, "must divide the simulations")])
def test_impossible_sim_batches_are_one_line_errors(batch, message):
    with pytest.raises(ValueError, match=message):
        PlannerConfig(num_simulations=64, sim_batch=batch).validate(ROCKS)
