"""The tree prior's scope (`prior_depth`) and forms (`prior_form`): the trees they build."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import domains
from pomcp_jax import rng
from pomcp_jax.action_selection import mean_visits, puct, ucb1, unpruned
from pomcp_jax.config import PlannerConfig, RulePrior
from pomcp_jax.search import search
from pomcp_jax.tree import UNVISITED, add_root, empty_tree

ROCKS = domains.make("rocksample", layout="paper-12x4")
EAST, CHECKS = 1, slice(5, 9)


def _east_and_uncertain_checks(features):
    """Suggests east, and the check of every rock whose guess is <= 50."""
    return jnp.concatenate([jnp.array([False, True, False, False, False]),
                            features["guess"] <= 50])


def _config(**kw):
    base = {"num_simulations": 400, "tree_knowledge": "rules", "prior_count": 10.0,
            "rules": RulePrior(_east_and_uncertain_checks, "test")}
    return PlannerConfig(**{**base, **kw})


def _search(config, seed=0):
    config = config.validate(ROCKS)
    key = rng.key(seed)
    instance = ROCKS.sample_instance(key)
    state = ROCKS.sample_state(rng.fold_in(key, 1), instance)
    particles = ROCKS.initial_belief(rng.fold_in(key, 2), instance, config.num_particles)
    summary = ROCKS.initial_summary(instance)
    return jax.jit(lambda k: search(k, ROCKS, config, instance, particles, state, summary))(
        rng.fold_in(key, 3))


def _depths(tree) -> np.ndarray:
    """int[N]: edges from the root to each node (a child's index is above its parent's)."""
    children = np.asarray(tree.children)
    depth = np.zeros(children.shape[0], np.int64)
    for node in range(int(tree.num_nodes)):
        kids = children[node][children[node] != UNVISITED]
        depth[kids] = depth[node] + 1
    return depth


@pytest.mark.parametrize("depth", [0, 1, 2])
def test_prior_sits_on_nodes_up_to_the_prior_depth_only(depth):
    tree = _search(_config(prior_depth=depth))
    used = int(tree.num_nodes)
    node_depth = _depths(tree)[:used]
    marked = np.asarray(tree.prior_mask)[:used].any(axis=1)
    # every node has a suggestion (east is always legal here), so marks follow the depth
    assert marked[node_depth <= depth].all()
    assert not marked[node_depth > depth].any()
    assert (node_depth > depth).any()


def test_prior_depth_all_marks_every_node_as_the_unscoped_prior():
    scoped = _search(_config(prior_depth=10_000))
    every = _search(_config(prior_depth=None))
    np.testing.assert_array_equal(np.asarray(scoped.prior_mask), np.asarray(every.prior_mask))
    np.testing.assert_array_equal(np.asarray(scoped.visits), np.asarray(every.visits))


@pytest.mark.parametrize("form", ["mean", "puct", "unprune"])
def test_exploration_forms_keep_the_statistics_real(form):
    tree = _search(_config(prior_form=form))
    visits = np.asarray(tree.visits)
    assert np.array_equal(visits, np.round(visits))  # whole simulations, no pseudo-visits
    assert visits[0].sum() == 400 == int(tree.node_visits[0])
    assert np.asarray(tree.prior_mask)[0, EAST]  # the mask is still recorded


def test_visits_form_adds_exactly_the_pseudo_visits():
    tree = _search(_config(prior_form="visits", prior_value=3.0))
    mask = np.asarray(tree.prior_mask)
    real = np.asarray(tree.visits) - 10.0 * mask
    assert (real >= 0).all() and np.array_equal(real, np.round(real))
    assert real[0].sum() == 400


@pytest.mark.parametrize("form", ["visits", "mean", "puct", "unprune"])
def test_a_prior_that_suggests_nothing_is_plain_pomcp(form):
    never = RulePrior(lambda f: jnp.zeros(ROCKS.num_actions, bool), "never")
    legal = _search(PlannerConfig(num_simulations=300))
    silent = _search(_config(num_simulations=300, prior_form=form, rules=never))
    for field in ("visits", "return_sum", "node_visits", "children"):
        np.testing.assert_array_equal(np.asarray(getattr(legal, field)),
                                      np.asarray(getattr(silent, field)), err_msg=field)


def test_unprune_descends_into_suggested_actions_until_the_node_has_enough_visits():
    only_east = RulePrior(lambda f: jnp.arange(ROCKS.num_actions) == EAST, "east")
    early = _search(_config(num_simulations=40, prior_form="unprune", prior_count=50.0,
                            rules=only_east))
    root = np.asarray(early.visits[0])
    assert root[EAST] == 40 and root.sum() == 40
    late = _search(_config(num_simulations=300, prior_form="unprune", prior_count=50.0,
                           rules=only_east))
    root = np.asarray(late.visits[0])
    assert root[EAST] >= 50 and (np.delete(root, EAST) > 0).sum() >= 3


def _hand_tree(visits, sums, node_visits, mask):
    tree = add_root(empty_tree(2, len(visits), 1), jnp.asarray(mask), 0.0, 0.0)
    return tree.replace(visits=tree.visits.at[0].set(jnp.asarray(visits, jnp.float32)),
                        return_sum=tree.return_sum.at[0].set(jnp.asarray(sums, jnp.float32)),
                        node_visits=tree.node_visits.at[0].set(node_visits))


def test_puct_score_follows_the_formula():
    # Q = (1, 1.5), N(ha) = (4, 4), N(h) = 8, action 0 suggested with weight w:
    # pi = ((1 + w) / (2 + w), 1 / (2 + w)); scores Q + c * pi * 3 / 5.
    # They tie where c * 3/5 * w / (2 + w) = 0.5.
    tree = _hand_tree([4.0, 4.0], [4.0, 6.0], 8, [True, False])
    allowed = jnp.ones(2, bool)
    w = 10.0
    c_equal = 0.5 * (2 + w) / (w * 0.6)
    pick = lambda c: int(puct(rng.key(0), tree, 0, allowed, c, w))
    assert pick(0.9 * c_equal) == 1
    assert pick(1.1 * c_equal) == 0


def test_puct_values_an_unvisited_action_at_the_node_mean():
    # mean return 2 over 4 visits: the unvisited, suggested action 1 scores 2 plus the
    # larger bonus, so it beats action 0 (Q = 2, unsuggested, visited 4 times)
    tree = _hand_tree([4.0, 0.0], [8.0, 0.0], 4, [False, True])
    assert int(puct(rng.key(0), tree, 0, jnp.ones(2, bool), 1.0, 10.0)) == 1


def test_puct_without_a_suggestion_is_ucb1():
    tree = _hand_tree([4.0, 1.0, 0.0], [4.0, 0.0, 0.0], 5, [False, False, False])
    allowed = jnp.array([True, True, False])
    for c in (0.1, 1.0, 10.0):
        assert int(puct(rng.key(1), tree, 0, allowed, c, 10.0)) == \
            int(ucb1(rng.key(1), tree, 0, allowed, c))


def test_mean_form_values_pseudo_visits_at_the_node_mean():
    # Node mean 2 (8 over 4 visits); suggested action 0 has Q = 3 over 2 real visits, so
    # with 10 pseudo-visits at 2 it reads (6 + 20) / 12 over 12 visits. Action 1 (Q = 1,
    # N = 2) wins at large c (its bonus is larger), action 0 at c = 0.
    tree = _hand_tree([2.0, 2.0], [6.0, 2.0], 4, [True, False])
    allowed = jnp.ones(2, bool)
    log_n = np.log(5.0)
    q0, q1 = 26.0 / 12.0, 1.0
    c_equal = (q0 - q1) / (np.sqrt(log_n / 2) - np.sqrt(log_n / 12))
    pick = lambda c: int(mean_visits(rng.key(0), tree, 0, allowed, c, 10.0))
    assert pick(0.9 * c_equal) == 0
    assert pick(1.1 * c_equal) == 1


def test_unpruned_mask_opens_after_the_count():
    tree = _hand_tree([3.0, 0.0, 0.0], [3.0, 0.0, 0.0], 3, [True, False, False])
    allowed = jnp.array([True, True, False])
    assert np.asarray(unpruned(tree, 0, allowed, 4.0)).tolist() == [True, False, False]
    assert np.asarray(unpruned(tree, 0, allowed, 3.0)).tolist() == [True, True, False]
    nothing = _hand_tree([3.0, 0.0, 0.0], [3.0, 0.0, 0.0], 3, [False, False, True])
    assert np.asarray(unpruned(nothing, 0, allowed, 10.0)).tolist() == [True, True, False]


def test_default_form_is_puct_for_rules_and_visits_for_preferred_knowledge():
    assert _config().validate(ROCKS).prior_form == "puct"
    preferred = PlannerConfig(tree_knowledge="preferred").validate(ROCKS)
    assert preferred.prior_form == "visits"


def test_root_only_prior_keeps_no_node_summaries():
    config = _config(prior_depth=0).validate(ROCKS)
    assert not config.needs_node_summaries and not config.prior_below_root
    assert _config(prior_depth=1).validate(ROCKS).needs_node_summaries


@pytest.mark.parametrize("bad, message", [
    ({"prior_form": "bonus"}, "unknown prior form"),
    ({"prior_depth": -1}, "prior depth must be >= 0"),
])
def test_bad_prior_settings_are_one_line_errors(bad, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(_config(), **bad).validate(ROCKS)
