"""The planner on cases with known answers: tree invariants, UCB, priors, beliefs, episodes."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import textwrap
import time

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from planner_helpers import Bandit, root_search

import domains
from pomcp_jax import belief, rng
from pomcp_jax.action_selection import best_action
from pomcp_jax.action_selection import ucb1 as ucb_action
from pomcp_jax.config import PlannerConfig, RulePrior
from pomcp_jax.episode import episode_runner, run_episode, run_episodes, sample_instances
from pomcp_jax.evaluate import chunk_sizes, compiled_episodes, evaluate, worker_pool
from pomcp_jax.search import search
from pomcp_jax.tree import (
    UNVISITED,
    add_root,
    backup,
    discounted_returns,
    empty_tree,
    expand,
    q_values,
)

TIGER = domains.make("tiger")
ROCKS = domains.make("rocksample", layout="paper-12x4")


def test_tiger_tree_has_one_node_per_simulation_and_root_visits_sum_to_simulations():
    tree = root_search(TIGER, PlannerConfig(num_simulations=300))
    assert int(tree.num_nodes) == 301
    assert int(tree.node_visits[0]) == 300
    assert float(tree.visits[0].sum()) == 300.0


def test_no_edge_is_written_twice():
    tree = root_search(ROCKS, PlannerConfig(num_simulations=500))
    children = np.asarray(tree.children).ravel()
    linked = children[children != UNVISITED]
    assert len(linked) == len(set(linked)) == int(tree.num_nodes) - 1
    assert set(linked) == set(range(1, int(tree.num_nodes)))


def test_node_visits_equal_the_visits_of_their_incoming_edge():
    tree = root_search(ROCKS, PlannerConfig(num_simulations=400))
    children = np.asarray(tree.children)
    visits = np.asarray(tree.visits)
    node_visits = np.asarray(tree.node_visits)
    for node, action in zip(*np.nonzero((children != UNVISITED).any(axis=2))):
        kids = children[node, action][children[node, action] != UNVISITED]
        # Every simulation through an edge either stops at it or enters one of its children.
        assert node_visits[kids].sum() <= visits[node, action]


def test_ucb_picks_an_unvisited_action_before_any_visited_one():
    tree = empty_tree(4, 3, 1)
    tree = add_root(tree, jnp.zeros(3, bool), 0.0, 0.0)
    tree = tree.replace(visits=tree.visits.at[0].set(jnp.array([5.0, 0.0, 3.0])),
                        return_sum=tree.return_sum.at[0].set(jnp.array([500.0, 0.0, 300.0])),
                        node_visits=tree.node_visits.at[0].set(8))
    picks = jax.vmap(lambda k: ucb_action(k, tree, 0, jnp.ones(3, bool), 1.0))(
        jax.vmap(rng.key)(jnp.arange(50)))
    assert set(np.asarray(picks)) == {1}


def test_ucb_breaks_ties_at_random_among_the_best():
    tree = add_root(empty_tree(4, 4, 1), jnp.zeros(4, bool), 0.0, 0.0)
    allowed = jnp.array([True, True, False, True])
    picks = np.asarray(jax.vmap(lambda k: ucb_action(k, tree, 0, allowed, 1.0))(
        jax.vmap(rng.key)(jnp.arange(600))))
    counts = np.bincount(picks, minlength=4)
    assert counts[2] == 0
    assert all(150 < c < 250 for c in counts[[0, 1, 3]])


def test_ucb_score_follows_the_formula():
    tree = add_root(empty_tree(4, 2, 1), jnp.zeros(2, bool), 0.0, 0.0)
    # Q = 1 with N = 4 and Q = 0 with N = 1 at N(h) = 5: bonuses c*sqrt(ln 6 / N).
    tree = tree.replace(visits=tree.visits.at[0].set(jnp.array([4.0, 1.0])),
                        return_sum=tree.return_sum.at[0].set(jnp.array([4.0, 0.0])),
                        node_visits=tree.node_visits.at[0].set(5))
    c_equal = 1.0 / (np.sqrt(np.log(6.0)) * (1.0 - 0.5))  # the c where both scores tie
    pick = lambda c: int(ucb_action(rng.key(0), tree, 0, jnp.ones(2, bool), c))
    assert pick(0.9 * c_equal) == 0
    assert pick(1.1 * c_equal) == 1


def test_one_step_problem_finds_the_best_arm():
    bandit = Bandit()
    tree = root_search(bandit, PlannerConfig(num_simulations=400))
    q = np.asarray(q_values(tree, 0))
    assert int(best_action(rng.key(0), tree, jnp.ones(4, bool))) == 2
    np.testing.assert_allclose(q, bandit.payout, atol=0.35)


def test_tiger_listens_first_at_enough_simulations():
    # c = reward range (110) is small against Tiger's rollout returns (hundreds), which lets
    # UCB lock onto an early leader; with c on the scale of the returns the known answer holds.
    config = PlannerConfig(num_simulations=2048, exploration=600.0).validate(TIGER)
    instance = TIGER.sample_instance(rng.key(0))
    state = TIGER.sample_state(rng.key(1), instance)
    summary = TIGER.initial_summary(instance)

    def first_action(key):
        particles = TIGER.initial_belief(key, instance, 2048)
        tree = search(key, TIGER, config, instance, particles, state, summary)
        return best_action(key, tree, jnp.ones(3, bool))

    actions = jax.jit(jax.vmap(first_action))(jax.vmap(rng.key)(jnp.arange(8)))
    assert set(np.asarray(actions)) == {0}


def test_discounted_returns_match_a_python_loop():
    rewards = jnp.array([1.0, -2.0, 0.5, 0.0, 0.0])
    got = np.asarray(discounted_returns(rewards, jnp.int32(3), jnp.float32(4.0), 0.9))
    expect, ret = [], 4.0
    for r in [0.5, -2.0, 1.0]:
        ret = r + 0.9 * ret
        expect.append(ret)
    np.testing.assert_allclose(got[:3], expect[::-1], rtol=1e-6)


def test_backup_adds_returns_to_exactly_the_path_edges():
    tree = add_root(empty_tree(4, 2, 1), jnp.zeros(2, bool), 0.0, 0.0)
    tree = expand(tree, 0, 1, 0, jnp.zeros(2, bool), 0.0, 0.0, jnp.bool_(True))
    tree = backup(tree, jnp.array([0, 1, 0]), jnp.array([1, 0, 0]),
                  jnp.array([1.0, 2.0, 0.0]), jnp.int32(2), jnp.float32(10.0), 0.5)
    np.testing.assert_allclose(np.asarray(tree.visits[:2]), [[0, 1], [1, 0]])
    # Edge (1, 0): 2 + 0.5 * 10 = 7; edge (0, 1): 1 + 0.5 * 7 = 4.5.
    np.testing.assert_allclose(np.asarray(tree.return_sum[:2]), [[0, 4.5], [7, 0]])
    np.testing.assert_array_equal(np.asarray(tree.node_visits[:2]), [1, 1])


def test_batched_backup_adds_what_the_unbatched_loop_adds():
    # vmapped, backup is a scatter over every path entry rather than a loop over the used ones
    trees = [add_root(empty_tree(6, 3, 2), jnp.zeros(3, bool), 0.0, 0.0) for _ in range(3)]
    trees = [expand(t, 0, a, 1, jnp.zeros(3, bool), 0.0, 0.0, jnp.bool_(True))
             for a, t in enumerate(trees)]
    nodes = jnp.array([[0, 1, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]])
    actions = jnp.array([[0, 2, 1, 1], [1, 0, 0, 0], [2, 0, 0, 0]])
    rewards = jnp.array([[1.0, -2.0, 5.0, 5.0], [0.5, 3.0, 0.0, 0.0], [7.0, 0.0, 0.0, 0.0]])
    lengths, leaves = jnp.array([2, 2, 1]), jnp.array([4.0, -1.0, 0.25])
    stacked = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *trees)
    batched = jax.vmap(lambda *a: backup(*a, 0.95))(stacked, nodes, actions, rewards, lengths,
                                                    leaves)
    for i, tree in enumerate(trees):
        one = backup(tree, nodes[i], actions[i], rewards[i], lengths[i], leaves[i], 0.95)
        for field in ("visits", "return_sum", "node_visits"):
            np.testing.assert_array_equal(np.asarray(getattr(batched, field)[i]),
                                          np.asarray(getattr(one, field)))
        assert float(one.visits.sum()) == int(lengths[i])


def test_expand_without_do_changes_nothing_visible():
    tree = add_root(empty_tree(3, 2, 2), jnp.zeros(2, bool), 0.0, 0.0)
    same = expand(tree, 0, 1, 1, jnp.ones(2, bool), 10.0, 20.0, jnp.bool_(False))
    assert int(same.num_nodes) == 1 and int(same.children[0, 1, 1]) == UNVISITED


@pytest.mark.parametrize("num_actions", [3, 32, 37])
def test_expand_writes_the_prior_row_of_any_mask(num_actions):
    # the row goes through 32-action words (`tree._packed`); 37 = RockSample's 32 rocks
    masks = np.random.default_rng(num_actions).random((4, num_actions)) < 0.5
    tree = add_root(empty_tree(5, num_actions, 2), jnp.asarray(masks[0]), 10.0, 2.0)
    for i in range(1, 4):
        tree = jax.jit(expand)(tree, 0, i - 1, 0, jnp.asarray(masks[i]), 10.0, 2.0,
                               jnp.bool_(True))
    np.testing.assert_array_equal(np.asarray(tree.prior_mask[:4]), masks)
    np.testing.assert_array_equal(np.asarray(tree.visits[:4]), np.where(masks, 10.0, 0.0))
    np.testing.assert_array_equal(np.asarray(tree.return_sum[:4]), np.where(masks, 20.0, 0.0))


def _rules_config(mask_fn, **kw):
    return PlannerConfig(num_simulations=300, tree_knowledge="rules",
                         rules=RulePrior(mask_fn, "test"), prior_form="visits",
                         prior_count=7.0, prior_value=3.0, **kw)


def test_rule_prior_sits_exactly_where_the_mask_says():
    # Suggest east and the check of every rock whose guess is <= 50. At the root every guess
    # is 50; below (check i, good) rock i's guess rises above 50, below (check i, bad) it
    # falls: the child's prior must follow exactly, and nothing else may carry a prior.
    def mask(features):
        checks = features["guess"] <= 50
        return jnp.concatenate([jnp.array([False, True, False, False, False]), checks])

    tree = root_search(ROCKS, _rules_config(mask))
    prior = np.asarray(tree.prior_mask)
    children = np.asarray(tree.children)
    assert prior[0].tolist() == [False, True, False, False, False, True, True, True, True]
    assert not prior[: int(tree.num_nodes), [0, 2, 3, 4]].any()
    seen = 0
    for rock in range(4):
        for obs, suggested in ((1, False), (2, True)):
            child = children[0, 5 + rock, obs]
            if child != UNVISITED:
                seen += 1
                expect = [r != rock or suggested for r in range(4)]
                assert prior[child, 5:].tolist() == expect
    assert seen >= 6
    visits = np.asarray(tree.visits)
    # A prior adds exactly prior_count visits: the rest of an edge's visits are whole
    # simulations, so at most the root's 300.
    real = visits - 7.0 * prior
    assert (real >= 0).all() and np.allclose(real, np.round(real))


def test_every_node_prior_follows_the_exact_belief_along_its_path():
    # The same guess-dependent mask, checked at every node of the tree: replaying each
    # root-to-node path (moves and samples are deterministic in the observable state; the
    # summary takes the edge's observation) must give exactly the node's prior.
    def mask(features):
        return jnp.concatenate([jnp.array([False, True, False, False, False]),
                                features["guess"] <= 50])

    config = _rules_config(mask, num_particles=300)
    tree = root_search(ROCKS, config)
    key = rng.key(0)
    instance = ROCKS.sample_instance(key)
    root = ROCKS.sample_state(rng.fold_in(key, 1), instance)
    step, update = jax.jit(ROCKS.step), jax.jit(ROCKS.update_summary)
    suggested = jax.jit(lambda summary, state: mask(ROCKS.features(summary, state, instance))
                        & ROCKS.legal_actions(state, instance))
    children, prior = np.asarray(tree.children), np.asarray(tree.prior_mask)
    frontier, checked = [(0, root, ROCKS.initial_summary(instance))], 0
    while frontier:
        node, state, summary = frontier.pop()
        for action, obs in zip(*np.nonzero(children[node] != UNVISITED)):
            child = int(children[node, action, obs])
            next_state = step(rng.key(1), state, jnp.int32(action), instance)[0]
            next_summary = update(summary, state, jnp.int32(action), jnp.int32(obs), instance)
            if not bool(next_state.done):
                assert prior[child].tolist() == np.asarray(
                    suggested(next_summary, next_state)).tolist(), (node, action, obs)
                checked += 1
            frontier.append((child, next_state, next_summary))
    assert checked > 200 and (prior[1:int(tree.num_nodes), 5:].sum(axis=1) == 3).any()


def test_prior_counts_and_values_start_suggested_actions_only():
    def mask(features):
        return jnp.array([True] + [False] * 8)

    config = dataclasses.replace(_rules_config(mask, max_depth=1), num_simulations=1)
    tree = root_search(ROCKS, config)
    visits = np.asarray(tree.visits[0])
    sums = np.asarray(tree.return_sum[0])
    # North starts at N = 7, sum 7 * 3; the one simulation tried an unvisited action (N = 0
    # scores +inf), so exactly one other action has one real visit.
    assert visits[0] == 7.0 and sums[0] == pytest.approx(21.0)
    others = np.delete(visits, 0)
    assert sorted(others.tolist()) == [0.0] * 7 + [1.0]


def test_priors_default_to_n_10_and_v_c():
    config = PlannerConfig(num_simulations=10, tree_knowledge="preferred").validate(ROCKS)
    assert config.prior_value == ROCKS.reward_range and config.prior_count == 10.0
    rules = PlannerConfig(tree_knowledge="rules", rules=RulePrior(lambda f: f)).validate(ROCKS)
    assert rules.prior_value == ROCKS.reward_range


@pytest.mark.parametrize("bad, message", [
    ({"num_simulations": 0}, "simulations must be >= 1"),
    ({"num_particles": 0}, "particles must be >= 1"),
    ({"tree_knowledge": "smart"}, "unknown tree knowledge"),
    ({"rollout_knowledge": "rules"}, "unknown rollout knowledge"),
    ({"tree_knowledge": "rules"}, "needs a rules function"),
    ({"prior_count": -1.0}, "prior count"),
])
def test_impossible_configs_are_one_line_errors(bad, message):
    with pytest.raises(ValueError, match=message):
        PlannerConfig(**bad).validate(ROCKS)


def test_particle_update_matches_bayes_after_listening():
    instance = TIGER.sample_instance(rng.key(0))
    particles = TIGER.initial_belief(rng.key(1), instance, 20000)
    state = TIGER.sample_state(rng.key(2), instance)
    summary = TIGER.update_summary(TIGER.initial_summary(instance), state, 0, 0, instance)
    new, depleted = belief.update(rng.key(3), TIGER, instance, particles, jnp.int32(0),
                                  jnp.int32(0), summary, state)
    assert not bool(depleted)
    assert abs(float(jnp.mean(new.tiger == 0)) - 0.85) < 0.015


def test_depleted_belief_is_rebuilt_from_the_summary_and_counted():
    instance = ROCKS.sample_instance(rng.key(0))
    state = ROCKS.sample_state(rng.key(1), instance)
    particles = ROCKS.initial_belief(rng.key(2), instance, 64)
    # Every particle says rock 0 is worthless; then a perfect check (distance 0 reads right
    # always) reports it good: no particle survives.
    particles = particles.replace(valuable=particles.valuable & ~jnp.uint32(1))
    on_rock = state.replace(pos=instance.rock_pos[0])
    particles = particles.replace(pos=jnp.broadcast_to(instance.rock_pos[0], (64, 2)))
    summary = ROCKS.initial_summary(instance)
    summary = ROCKS.update_summary(summary, on_rock, jnp.int32(5), jnp.int32(1), instance)
    new, depleted = belief.update(rng.key(3), ROCKS, instance, particles, jnp.int32(5),
                                  jnp.int32(1), summary, on_rock)
    assert bool(depleted)
    assert bool(jnp.all((new.valuable & 1) == 1))  # rebuilt from the exact posterior
    assert bool(jnp.all(new.pos == instance.rock_pos[0]))


def test_systematic_resampling_follows_the_weights():
    weights = jnp.array([0.0, 1.0, 3.0, 0.0])
    index = np.asarray(belief.systematic_resample(rng.key(0), jnp.tile(weights, 250)))
    counts = np.bincount(index % 4, minlength=4)
    assert counts[0] == counts[3] == 0
    assert abs(counts[2] / counts[1] - 3.0) < 0.05


def test_episodes_are_deterministic_per_seed_and_independent_of_batching():
    config = PlannerConfig(num_simulations=64)
    key = rng.key(5)
    indices = jnp.arange(4)
    instances = sample_instances(ROCKS, key, indices)
    a = run_episodes(key, ROCKS, instances, config)
    b = run_episodes(key, ROCKS, instances, config)
    c = run_episodes(key, ROCKS, jax.tree_util.tree_map(lambda x: x[2:], instances), config,
                     indices=indices[2:])
    np.testing.assert_array_equal(a.actions, b.actions)
    np.testing.assert_array_equal(a.actions[2:], c.actions)
    np.testing.assert_array_equal(a.discounted_return[2:], c.discounted_return)
    # Vmapped lanes (the accelerator path) play the same episodes as the CPU's plain scan.
    config = config.validate(ROCKS)
    for lanes in (1, 2):
        d = episode_runner(ROCKS, config, lanes)(key, indices.astype(jnp.int32), instances)
        np.testing.assert_array_equal(a.actions, d.actions)


def test_padding_slots_play_nothing():
    config = PlannerConfig(num_simulations=64)
    key = rng.key(5)
    instances = sample_instances(ROCKS, key, jnp.arange(3))
    full = run_episodes(key, ROCKS, instances, config)
    padded = episode_runner(ROCKS, config.validate(ROCKS))(
        key, jnp.asarray([0, -1, 2], jnp.int32), instances)
    assert int(padded.steps[1]) == 0 and (np.asarray(padded.actions[1]) == -1).all()
    for e in (0, 2):
        np.testing.assert_array_equal(full.actions[e], padded.actions[e])


@pytest.mark.parametrize("episodes,batch,workers", [(50, 7, 2), (50, 8, 1), (1000, 8, 2),
                                                     (5, 8, 3), (1, 1, 2), (13, 4, 4)])
def test_chunks_cover_the_episodes_and_shrink_towards_the_end(episodes, batch, workers):
    sizes = chunk_sizes(episodes, batch, workers)
    assert sum(sizes) == episodes and all(1 <= s <= batch for s in sizes)
    if workers == 1:
        assert sizes[:-1] == [batch] * (len(sizes) - 1)
    else:
        assert sizes == sorted(sizes, reverse=True)
        # the last 2 * workers chunks together hold at most about one full chunk per worker
        assert sum(sizes[-2 * workers:]) <= workers * batch


def test_chunks_of_any_size_give_the_same_episodes():
    config = PlannerConfig(num_simulations=64)
    one = evaluate(ROCKS, config, seed=3, episodes=5, batch=1, progress=False)
    # batch 4: a chunk of 4 then one of 1 in 3 padding slots
    four = evaluate(ROCKS, config, seed=3, episodes=5, batch=4, progress=False)
    np.testing.assert_array_equal(one.results.actions, four.results.actions)
    np.testing.assert_array_equal(one.results.discounted_return,
                                  four.results.discounted_return)


def test_a_second_evaluation_reuses_the_compiled_episodes_of_the_first():
    config = PlannerConfig(num_simulations=8, max_depth=3)
    first = evaluate(TIGER, config, seed=0, episodes=2, batch=2, progress=False)
    again = evaluate(TIGER, config, seed=1, episodes=2, batch=2, progress=False)
    assert first.compile_s > 0 and again.compile_s == 0.0
    assert compiled_episodes.cache_info().maxsize == 32  # bounded, as episode_runner's


def test_episode_bookkeeping_is_consistent():
    config = PlannerConfig(num_simulations=64, record_features=True)
    key = rng.key(1)
    out = run_episodes(key, ROCKS, sample_instances(ROCKS, key, jnp.arange(2)), config)
    for e in range(2):
        steps = int(out.steps[e])
        rewards = np.asarray(out.rewards[e])
        assert (np.asarray(out.actions[e, :steps]) >= 0).all()
        assert (np.asarray(out.actions[e, steps:]) == -1).all()
        assert float(out.undiscounted_return[e]) == pytest.approx(rewards.sum(), abs=1e-4)
        disc = (rewards * 0.95 ** np.arange(rewards.size)).sum()
        assert float(out.discounted_return[e]) == pytest.approx(disc, abs=1e-3)
        assert int(out.features["dist"][e, 0].min()) >= 0


def test_run_episode_is_traced_once_across_episodes():
    config = PlannerConfig(num_simulations=16).validate(TIGER)
    traced = chex.assert_max_traces(n=1)(
        lambda key, inst: run_episode(key, TIGER, config, inst))
    fn = jax.jit(traced)
    instance = TIGER.sample_instance(rng.key(0))
    for seed in range(3):
        jax.block_until_ready(fn(rng.key(seed), instance))


def test_battery_episode_reaches_the_goal_with_legal_knowledge():
    battery = domains.make("battery", length=10)
    key = rng.key(0)
    out = run_episodes(key, battery, sample_instances(battery, key, jnp.arange(2)),
                       PlannerConfig(num_simulations=256))
    assert bool(jnp.all(out.discounted_return > 80))


def test_worker_processes_give_the_episodes_of_one_process_each_on_one_core():
    config = PlannerConfig(num_simulations=64)
    one = evaluate(TIGER, config, seed=3, episodes=4, batch=1, workers=1)
    two = evaluate(TIGER, config, seed=3, episodes=4, batch=1, workers=2)
    np.testing.assert_array_equal(one.results.discounted_return,
                                  two.results.discounted_return)
    if hasattr(os, "sched_getaffinity"):
        pool = worker_pool(2)
        cores = [pool.submit(os.sched_getaffinity, 0).result() for _ in range(4)]
        assert all(len(c) == 1 for c in cores)


def test_a_pool_of_another_size_replaces_the_live_one():
    first = worker_pool(1)
    pid = first.submit(os.getpid).result()
    second = worker_pool(2)
    assert second is not first and worker_pool(2) is second
    deadline = time.monotonic() + 15
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(pid)  # the old pool's worker was shut down, not left running


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as stat:  # a zombie waiting to be reaped is gone too
            return stat.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not os.path.isdir("/proc"), reason="reads /proc")
def test_workers_exit_when_the_run_that_started_them_is_killed():
    script = textwrap.dedent("""
        import os, signal, time
        from pomcp_jax.evaluate import worker_pool
        pool = worker_pool(1)
        print(pool.submit(os.getpid).result(), flush=True)
        pool.submit(time.sleep, 120)  # a long chunk of episodes
        time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGKILL)  # no exit handler runs
    """)
    out = subprocess.run([sys.executable, "-c", script], check=False, capture_output=True,
                         text=True, timeout=120)
    worker = int(out.stdout.split()[0])
    deadline = time.monotonic() + 15
    while _alive(worker) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _alive(worker)
