"""Battery: every rule of docs/domains.md "Battery", one test each.

Functions are jitted once at module level and vmapped over many keys or cases, so the whole
file compiles a handful of programs. Statistical checks allow 4 binomial standard deviations.
"""

import math

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import domains
from domains.battery import (
    ADVANCE,
    CHECK,
    NONE,
    RECHARGE,
    SENSOR,
    Battery,
    BatteryState,
    BatterySummary,
    K,
)
from pomcp_jax import rng

L = 12
B = Battery(L)
INST = B.instance_from_stations([3, 5, 9])  # gaps 3, 2, 4 and 3 to the goal
N = 20000  # draws for statistical tests

# (keys[n], states[n], actions[n]) -> batched step; the instance is shared
STEP_MANY = jax.jit(jax.vmap(B.step, in_axes=(0, 0, 0, None)))
UPDATE = jax.jit(jax.vmap(B.update_summary, in_axes=(0, 0, 0, 0, None)))
FEATURES = jax.jit(jax.vmap(B.features, in_axes=(0, 0, None)))


def keys(n, seed=0):
    return rng.split(rng.key(seed), n)


def state(pos, level=5, done=False):
    """One state (scalar fields)."""
    return BatteryState(pos=jnp.int32(pos), level=jnp.int32(level), done=jnp.bool_(done))


def states(pos, level, done=False, n=1):
    """n copies of one state (fields int32[n] / bool[n])."""
    return BatteryState(pos=jnp.full(n, pos, jnp.int32), level=jnp.full(n, level, jnp.int32),
                        done=jnp.full(n, done, bool))


def step_many(pos, level, action, n=256, done=False, seed=0):
    return STEP_MANY(keys(n, seed), states(pos, level, done, n), jnp.full(n, action), INST)


def summaries(probs):
    return BatterySummary(level_probs=jnp.asarray(probs, jnp.float32))


def assert_binomial(count, n, p):
    """`count` successes of `n` draws agree with probability `p` to 4 sigma."""
    sigma = math.sqrt(n * p * (1 - p))
    assert abs(count - n * p) <= 4 * sigma + 1e-9, (count, n * p, sigma)


def random_priors(n, seed=0):
    """n random level distributions with some zeros: float32[n, 11]."""
    g = np.random.default_rng(seed)
    p = g.dirichlet(np.full(11, 0.5), size=n) * (g.random((n, 11)) < 0.7)
    p[:, 10] += 1e-3
    return (p / p.sum(1, keepdims=True)).astype(np.float32)


# -- construction ------------------------------------------------------------------------

def test_from_options_defaults_to_length_35_and_spec_constants():
    b = Battery.from_options()
    assert b.length == 35 and Battery.from_options(length=75).length == 75
    assert (b.name, b.num_actions, b.num_observations) == ("battery", 3, 12)
    assert (b.discount, b.reward_range, b.max_steps) == (1.0, 50.0, 1000)
    assert b.action_names == ("check", "advance", "recharge")
    assert hash(b) == hash(Battery(35)) and b == Battery(35)


@pytest.mark.parametrize("length", [0, -3, 2.5, True, "35"])
def test_impossible_length_is_a_value_error(length):
    with pytest.raises(ValueError, match="path length"):
        Battery.from_options(length=length)


def test_registry_builds_battery_and_rejects_bad_length():
    assert domains.make("battery") == Battery(35)
    assert domains.make("battery", length=40).length == 40
    with pytest.raises(ValueError):
        domains.make("battery", length=0)


def test_episode_starts_at_position_zero_with_full_battery():
    s = B.sample_state(rng.key(0), INST)
    assert (int(s.pos), int(s.level), bool(s.done)) == (0, 10, False)
    belief = B.initial_belief(rng.key(0), INST, 7)
    assert belief.pos.shape == (7,) and belief.level.dtype == jnp.int32
    assert np.all(belief.pos == 0) and np.all(belief.level == 10) and not np.any(belief.done)
    np.testing.assert_array_equal(B.initial_summary(INST).level_probs, np.eye(11)[10])


# -- stations ----------------------------------------------------------------------------

@pytest.mark.parametrize("length", [1, 4, 5, 6, 35, 75])
def test_stations_are_one_to_four_apart_and_the_last_is_within_four_of_the_goal(length):
    b = Battery(length)
    stations = np.asarray(jax.jit(jax.vmap(b.sample_instance))(keys(2000)).stations)
    assert stations.shape == (2000, length + 1)
    assert not stations[:, 0].any() and not stations[:, length].any()
    for row in stations:
        where = np.flatnonzero(row)
        if length <= K:
            assert where.size == 0
            continue
        stops = np.concatenate([[0], where])
        assert np.all(np.diff(stops) >= 1) and np.all(np.diff(stops) <= K)
        assert where[-1] + K >= length  # generation stopped: the goal is within reach
        assert np.all(stops[:-1] + K < length)  # and it did not stop early


def test_station_gaps_are_uniform_on_one_to_four():
    stations = np.asarray(jax.jit(jax.vmap(Battery(35).sample_instance))(keys(N)).stations)
    first = stations.argmax(1)  # the first gap, from the start at 0
    for gap in range(1, K + 1):
        assert_binomial(int(np.sum(first == gap)), N, 0.25)


def test_instance_from_stations_marks_exactly_those_positions():
    np.testing.assert_array_equal(np.flatnonzero(INST.stations), [3, 5, 9])
    assert INST.stations.shape == (L + 1,)


# -- transitions and rewards -------------------------------------------------------------

def test_advance_on_empty_battery_ends_with_minus_100():
    s, obs, r, done = step_many(7, 0, ADVANCE)
    assert np.all(r == -100.0) and np.all(done) and np.all(s.done)
    assert np.all(s.pos == 7) and np.all(s.level == 0) and np.all(obs == NONE)


def test_advance_moves_one_step_for_a_tenth():
    s, obs, r, done = step_many(2, 5, ADVANCE)
    assert np.all(s.pos == 3) and np.all(np.isin(s.level, [4, 5]))
    np.testing.assert_allclose(r, -0.1)
    assert not np.any(done) and np.all(obs == NONE)


def test_advance_onto_the_goal_ends_with_plus_100():
    s, obs, r, done = step_many(L - 1, 1, ADVANCE)
    assert np.all(s.pos == L) and np.all(r == 100.0) and np.all(done) and np.all(obs == NONE)
    assert np.any(s.level == 0)  # arriving while the last level drains still counts


def test_advance_drains_one_level_with_probability_0_8():
    s, *_ = step_many(0, 6, ADVANCE, n=N)
    assert set(np.unique(s.level)) == {5, 6}
    assert_binomial(int(np.sum(s.level == 5)), N, 0.8)


def test_check_costs_a_tenth_and_changes_nothing():
    s, _, r, done = step_many(4, 6, CHECK)
    np.testing.assert_allclose(r, -0.1)
    assert np.all(s.pos == 4) and np.all(s.level == 6) and not np.any(done)


def test_check_reads_true_level_w_p_0_9_else_a_neighbour_forced_inwards_at_the_ends():
    levels = jnp.repeat(jnp.arange(11, dtype=jnp.int32), N)
    n = levels.size
    batch = BatteryState(pos=jnp.zeros(n, jnp.int32), level=levels, done=jnp.zeros(n, bool))
    _, obs, _, _ = STEP_MANY(keys(n), batch, jnp.full(n, CHECK), INST)
    obs = np.asarray(obs).reshape(11, N)
    expected = {0: {0: 0.9, 1: 0.1}, 10: {10: 0.9, 9: 0.1}}
    for level in range(11):
        want = expected.get(level, {level: 0.9, level - 1: 0.05, level + 1: 0.05})
        assert set(np.unique(obs[level])) == set(want)
        for reading, p in want.items():
            assert_binomial(int(np.sum(obs[level] == reading)), N, p)
            assert SENSOR[level, reading] == pytest.approx(p)


def test_recharge_at_a_station_costs_three_and_fills_the_battery():
    s, obs, r, done = step_many(5, 2, RECHARGE)
    assert np.all(s.level == 10) and np.all(s.pos == 5) and np.all(r == -3.0)
    assert not np.any(done) and np.all(obs == NONE)


def test_recharge_off_station_costs_hundred_not_terminal():
    s, obs, r, done = step_many(4, 2, RECHARGE)
    assert np.all(s.level == 2) and np.all(s.pos == 4) and np.all(r == -100.0)
    assert not np.any(done) and not np.any(s.done) and np.all(obs == NONE)


def test_ended_episode_is_absorbing_with_zero_reward():
    for action in (CHECK, ADVANCE, RECHARGE):
        s, obs, r, done = step_many(5, 0, action, done=True)
        assert np.all(s.pos == 5) and np.all(s.level == 0) and np.all(done) and np.all(s.done)
        assert np.all(r == 0.0) and np.all(obs == NONE)


def test_same_key_same_result_and_different_keys_differ():
    a = step_many(0, 6, ADVANCE, seed=3)
    b = step_many(0, 6, ADVANCE, seed=3)
    chex.assert_trees_all_equal(a, b)
    assert len(np.unique(a[0].level)) == 2
    i1 = B.sample_instance(rng.key(5))
    chex.assert_trees_all_equal(i1, B.sample_instance(rng.key(5)))
    assert not np.array_equal(i1.stations, Battery(L).sample_instance(rng.key(6)).stations)


# -- observation likelihood --------------------------------------------------------------

def test_obs_likelihood_is_the_sensor_model_for_check_and_one_zero_for_none():
    lik = jax.jit(jax.vmap(B.obs_likelihood, in_axes=(0, 0, 0, None)))
    lv, ob = np.meshgrid(np.arange(11), np.arange(12), indexing="ij")
    n = lv.size
    s = BatteryState(pos=jnp.zeros(n, jnp.int32), level=jnp.asarray(lv.ravel(), jnp.int32),
                     done=jnp.zeros(n, bool))
    obs = jnp.asarray(ob.ravel(), jnp.int32)
    checked = np.asarray(lik(s, jnp.full(n, CHECK), obs, INST)).reshape(11, 12)
    np.testing.assert_allclose(checked, SENSOR)
    np.testing.assert_allclose(checked.sum(1), 1.0, rtol=1e-6)
    assert checked[5, 5] == pytest.approx(0.9) and checked[5, 6] == pytest.approx(0.05)
    for action in (ADVANCE, RECHARGE):
        moved = np.asarray(lik(s, jnp.full(n, action), obs, INST)).reshape(11, 12)
        np.testing.assert_array_equal(moved, np.tile(np.arange(12) == NONE, (11, 1)))
    ended = np.asarray(lik(s.replace(done=jnp.ones(n, bool)), jnp.full(n, CHECK), obs, INST))
    np.testing.assert_array_equal(ended.reshape(11, 12)[:, NONE], 1.0)


# -- knowledge ---------------------------------------------------------------------------

def test_legal_actions_allow_recharge_only_at_a_station():
    legal = jax.jit(jax.vmap(B.legal_actions, in_axes=(0, None)))
    pos = jnp.arange(L + 1, dtype=jnp.int32)
    masks = np.asarray(legal(states(0, 5, n=L + 1).replace(pos=pos), INST))
    assert masks.shape == (L + 1, 3) and masks.dtype == bool
    assert masks[:, CHECK].all() and masks[:, ADVANCE].all()
    np.testing.assert_array_equal(np.flatnonzero(masks[:, RECHARGE]), [3, 5, 9])


def test_preferred_actions_follow_the_documented_rule():
    pref = jax.jit(B.preferred_actions)
    full, low = np.eye(11)[10], np.eye(11)[2]
    half = (np.eye(11)[2] + np.eye(11)[10]) / 2

    def mask(pos, probs):
        return pref(state(pos), summaries(probs), INST).tolist()

    assert mask(3, full) == [False, True, False]  # at a station, certainly enough charge
    assert mask(3, low) == [False, False, True]  # at a station, certainly too little
    assert mask(3, half) == [True, False, True]  # at a station, unsure: check or recharge
    assert mask(4, low) == [False, True, False]  # off station: nothing to do but advance
    assert mask(4, half) == [True, True, False]


def test_preferred_actions_are_never_all_false():
    pref = jax.jit(jax.vmap(B.preferred_actions, in_axes=(0, 0, None)))
    n = 2000
    pos = jnp.asarray(np.random.default_rng(1).integers(0, L + 1, n), jnp.int32)
    masks = np.asarray(pref(states(0, 5, n=n).replace(pos=pos),
                            summaries(random_priors(n, seed=1)), INST))
    assert masks.any(1).all()


# -- belief summary ----------------------------------------------------------------------

def p_reading(level, obs):
    """The sensor model written out again, independently of SENSOR."""
    if obs == level:
        return 0.9
    if level in (0, 10):
        return 0.1 if obs == (1 if level == 0 else 9) else 0.0
    return 0.05 if abs(obs - level) == 1 else 0.0


def test_check_update_is_bayes_rule_by_enumeration():
    priors = random_priors(40)
    for obs in range(11):
        n = len(priors)
        got = UPDATE(summaries(priors), states(3, 5, n=n), jnp.full(n, CHECK),
                     jnp.full(n, obs), INST).level_probs
        for prior, post in zip(priors, np.asarray(got)):
            joint = np.array([prior[lv] * p_reading(lv, obs) for lv in range(11)])
            want = joint / joint.sum() if joint.sum() > 0 else prior
            np.testing.assert_allclose(post, want, atol=1e-6)


def test_advance_update_conditions_on_survival_by_enumeration():
    priors = random_priors(40, seed=2)
    n = len(priors)
    got = np.asarray(UPDATE(summaries(priors), states(3, 5, n=n), jnp.full(n, ADVANCE),
                            jnp.full(n, NONE), INST).level_probs)
    for prior, post in zip(priors, got):
        want = np.zeros(11)
        for lv in range(1, 11):  # level 0 fails: that path ends
            want[lv] += 0.2 * prior[lv]
            want[lv - 1] += 0.8 * prior[lv]
        np.testing.assert_allclose(post, want / want.sum(), atol=1e-6)


def test_summary_updates_match_sampled_transitions():
    """Particles drawn from the summary, stepped by `step`, filtered by the observation:
    their histogram agrees with the exact update."""
    prior = summaries(random_priors(1, seed=3)[0])
    parts = jax.jit(B.sample_from_summary, static_argnums=4)(rng.key(9), prior, state(3),
                                                             INST, N)
    for action, obs in ((ADVANCE, NONE), (CHECK, 4), (CHECK, 10)):
        nxt, o, _, done = STEP_MANY(keys(N, 1), parts, jnp.full(N, action), INST)
        keep = np.asarray((o == obs) & ~done)
        hist = np.bincount(np.asarray(nxt.level)[keep], minlength=11)
        exact = np.asarray(B.update_summary(prior, state(3), action, obs, INST).level_probs)
        for lv in range(11):
            assert_binomial(int(hist[lv]), int(keep.sum()), float(exact[lv]))


def test_recharge_update_fills_at_a_station_and_changes_nothing_elsewhere():
    prior = random_priors(2, seed=4)
    got = np.asarray(UPDATE(summaries(prior), states(5, 5, n=2).replace(
        pos=jnp.array([5, 4], jnp.int32)), jnp.full(2, RECHARGE), jnp.full(2, NONE),
        INST).level_probs)
    np.testing.assert_array_equal(got[0], np.eye(11)[10])
    np.testing.assert_array_equal(got[1], prior[1])


def test_update_after_the_end_or_an_impossible_reading_keeps_the_summary():
    prior = np.eye(11, dtype=np.float32)[10]
    s = states(3, 5, n=2).replace(done=jnp.array([True, False]))
    got = np.asarray(UPDATE(summaries(np.stack([prior, prior])), s, jnp.full(2, CHECK),
                            jnp.full(2, 3), INST).level_probs)
    np.testing.assert_array_equal(got, np.stack([prior, prior]))


def test_summary_from_particles_is_the_histogram_of_live_levels():
    parts = BatteryState(pos=jnp.full(5, 2, jnp.int32), level=jnp.array([3, 3, 5, 10, 0]),
                         done=jnp.array([False, False, False, False, True]))
    got = jax.jit(B.summary_from_particles)(parts, B.initial_summary(INST), INST)
    want = np.zeros(11)
    want[[3, 5, 10]] = [0.5, 0.25, 0.25]
    np.testing.assert_allclose(got.level_probs, want)
    dead = parts.replace(done=jnp.ones(5, bool))
    fallback = B.summary_from_particles(dead, summaries(np.eye(11)[4]), INST)
    np.testing.assert_array_equal(fallback.level_probs, np.eye(11)[4])


def test_sample_from_summary_draws_levels_with_its_probabilities_and_copies_position():
    probs = random_priors(1, seed=5)[0]
    parts = jax.jit(B.sample_from_summary, static_argnums=4)(rng.key(2), summaries(probs),
                                                             state(7, 0), INST, N)
    assert parts.level.shape == (N,) and parts.level.dtype == jnp.int32
    assert np.all(parts.pos == 7) and not np.any(parts.done)
    counts = np.bincount(np.asarray(parts.level), minlength=11)
    assert counts.size == 11
    for lv in range(11):
        assert_binomial(int(counts[lv]), N, float(probs[lv]))


# -- features ----------------------------------------------------------------------------

def test_guess_is_floored_percent_of_level_at_least_and_exact_at_tenths():
    p = np.zeros((4, 11), np.float32)
    p[0, [0, 3, 7]] = [0.2, 0.1, 0.7]  # P(>=0) = 1.0, P(>=1..3) = 0.8, P(>=4..7) = 0.7
    p[1, [2, 9]] = [0.31, 0.69]  # 0.69 -> 60, 1.0 -> 100
    p[2, [0, 10]] = [0.95, 0.05]  # 0.05 -> 0
    p[3, [1, 2, 6, 9, 10]] = [0.2, 0.15, 0.2, 0.2, 0.25]  # float32 sums: 0.99999994, 0.79999995
    n = 4
    f = FEATURES(summaries(p), states(0, 5, n=n), INST)
    guess = np.asarray(f["guess"])
    assert guess.dtype == np.int32 and guess.shape == (n, 11)
    np.testing.assert_array_equal(guess[0], [100, 80, 80, 80, 70, 70, 70, 70, 0, 0, 0])
    np.testing.assert_array_equal(guess[1], [100, 100, 100, 60, 60, 60, 60, 60, 60, 60, 0])
    np.testing.assert_array_equal(guess[2], [100] + [0] * 10)
    np.testing.assert_array_equal(guess[3], [100, 100, 80, 60, 60, 60, 60, 40, 40, 40, 20])


def test_per_level_guess_rounding_sums_floored_level_percentages():
    # The authors' host: guess(L) = sum over levels >= L of floor10(100 p_level).
    per_level = Battery(L, guess_rounding="per-level")
    p = np.zeros((3, 11), np.float32)
    p[0, [0, 3, 7]] = [0.2, 0.1, 0.7]
    p[1, [8, 9, 10]] = [0.15, 0.25, 0.6]  # floors 10, 20, 60: sums 90 at L <= 8
    p[2, 6] = 1.0  # a certain level reads as the cumulative rounding does
    f = jax.vmap(per_level.features, in_axes=(0, 0, None))(summaries(p), states(0, 5, n=3),
                                                           INST)
    guess = np.asarray(f["guess"])
    np.testing.assert_array_equal(guess[0], [100, 80, 80, 80, 70, 70, 70, 70, 0, 0, 0])
    np.testing.assert_array_equal(guess[1], [90] * 9 + [80, 60])
    np.testing.assert_array_equal(guess[2], [100] * 7 + [0] * 4)
    cumulative = np.asarray(FEATURES(summaries(p), states(0, 5, n=3), INST)["guess"])
    assert (guess <= cumulative).all() and (guess[1] < cumulative[1]).any()


def test_guess_rounding_is_a_domain_option():
    assert domains.make("battery", guess_rounding="per-level").guess_rounding == "per-level"
    assert domains.make("battery").guess_rounding == "cumulative"
    with pytest.raises(ValueError, match="unknown guess rounding 'round'"):
        Battery(L, guess_rounding="round")


def test_guess_of_a_bayes_posterior_reads_exact_tenths():
    """A belief reached by the planner's own update still reads 70 at P = 0.7."""
    prior = np.zeros(11, np.float32)
    prior[[5, 7]] = [0.3, 0.7]  # reading 6 is as likely from 5 as from 7: ratio kept
    post = B.update_summary(summaries(prior), state(0), CHECK, 6, INST)
    assert float(post.level_probs[7]) == pytest.approx(0.7)
    guess = B.features(post, state(0), INST)["guess"]
    np.testing.assert_array_equal(guess, [100] * 6 + [70] * 2 + [0] * 3)


def test_dist_next_counts_stations_strictly_ahead_or_else_the_goal():
    pos = jnp.arange(L + 1, dtype=jnp.int32)
    f = FEATURES(summaries(np.tile(np.eye(11)[10], (L + 1, 1))),
                 states(0, 5, n=L + 1).replace(pos=pos), INST)
    #                       0  1  2  3  4  5  6  7  8  9 10 11 12
    np.testing.assert_array_equal(f["dist_next"], [3, 2, 1, 2, 1, 4, 3, 2, 1, 3, 2, 1, 0])
    assert f["dist_next"].dtype == jnp.int32
    np.testing.assert_array_equal(np.flatnonzero(f["at_station"]), [3, 5, 9])


def test_signature_names_the_features_and_actions_with_their_ranges():
    sig = B.signature
    assert sig.entity_size("level") == 11
    assert sig.value_range("percent") == tuple(range(0, 101, 10))
    assert sig.value_range("distance") == tuple(range(L + 1))
    assert [(p.name, p.args, p.value) for p in sig.features] == [
        ("guess", ("level",), "percent"), ("dist_next", (), "distance"), ("at_station", (), None)]
    assert [(a.name, a.action, a.args) for a in sig.actions] == [
        ("check", 0, ()), ("advance", 1, ()), ("recharge", 2, ())]
    f = B.features(B.initial_summary(INST), B.sample_state(rng.key(0), INST), INST)
    assert set(f) == {p.name for p in sig.features}
    assert f["at_station"].shape == () and f["at_station"].dtype == bool


# -- batching and tracing ----------------------------------------------------------------

def every_public_function(key):
    """Every public function of the domain, chained from one key: a dict of outputs."""
    k1, k2, k3, k4 = rng.split(key, 4)
    inst = B.sample_instance(k1)
    start = B.sample_state(k2, inst)
    belief = B.initial_belief(k2, inst, 6)
    summ = B.initial_summary(inst)
    action = rng.randint(k3, 0, 3)
    nxt, obs, reward, done = B.step(k4, start.replace(pos=rng.randint(k3, 0, L)), action, inst)
    return {
        "instance": inst, "start": start, "belief": belief, "summary": summ,
        "step": (nxt, obs, reward, done),
        "likelihood": B.obs_likelihood(nxt, action, obs, inst),
        "legal": B.legal_actions(nxt, inst),
        "preferred": B.preferred_actions(nxt, summ, inst),
        "update": B.update_summary(summ, start, action, obs, inst),
        "histogram": B.summary_from_particles(belief, summ, inst),
        "reinvigorated": B.sample_from_summary(k4, summ, nxt, inst, 5),
        "features": B.features(summ, nxt, inst),
    }


def test_every_public_function_jits_and_vmaps_over_a_leading_batch_axis():
    """vmap over 8 keys equals a sequential map (each element computed unbatched)."""
    ks = keys(8, 11)
    batched = jax.jit(jax.vmap(every_public_function))(ks)
    looped = jax.jit(lambda ks: jax.lax.map(every_public_function, ks))(ks)
    chex.assert_trees_all_close(batched, looped)
    assert batched["instance"].stations.shape == (8, L + 1)
    assert batched["belief"].level.shape == (8, 6)
    assert batched["reinvigorated"].level.shape == (8, 5)
    assert batched["features"]["guess"].shape == (8, 11)
    assert len(np.unique(batched["step"][0].pos)) > 1  # the cases do differ


def test_step_and_features_trace_once():
    @jax.jit
    @chex.assert_max_traces(n=1)
    def step(key, state, action, instance):
        return B.step(key, state, action, instance)

    @jax.jit
    @chex.assert_max_traces(n=1)
    def features(summary, state, instance):
        return B.features(summary, state, instance)

    s = B.sample_state(rng.key(0), INST)
    for t in range(5):
        s, *_ = step(rng.key(t), s, jnp.int32(t % 3), INST)
        features(summaries(random_priors(1, seed=t)[0]), s, B.sample_instance(rng.key(t)))


def test_a_particle_whose_battery_runs_dry_leaves_the_belief_when_the_real_one_goes_on():
    """That the episode goes on is observed: a particle at level 0 that advances ends its
    episode (-100), so it cannot explain a real advance that did not; kept, such particles
    sat in the belief as dead states every action of the search valued at 0."""
    from pomcp_jax import belief

    particles = BatteryState(pos=jnp.full(8, 1, jnp.int32),
                             level=jnp.asarray([0, 0, 0, 0, 4, 4, 5, 5], jnp.int32),
                             done=jnp.zeros(8, bool))
    real_next, obs, _, done = B.step(rng.key(1), state(1, level=4), ADVANCE, INST)
    assert not bool(done)
    summary = B.update_summary(summaries([0.5, 0, 0, 0, 0.25, 0.25, 0, 0, 0, 0, 0]),
                               state(1, level=4), ADVANCE, obs, INST)
    after, depleted = belief.update(rng.key(2), B, INST, particles, jnp.int32(ADVANCE), obs,
                                    summary, real_next, done)
    assert not bool(depleted)
    assert not np.asarray(after.done).any() and (np.asarray(after.level) >= 3).all()
