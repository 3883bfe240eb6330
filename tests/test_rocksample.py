"""RockSample(N, M): every rule of docs/domains.md "RockSample(N, M)", one test each.

Most tests use a hand-built 5x5 instance with 3 rocks; jitted functions are built once per
domain (`_jit`) and fed many cases through `vmap` to keep the file fast.
"""

from __future__ import annotations

import functools
import itertools

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import domains
from domains.rocksample import BAD, GOOD, NONE, RockInstance, RockSample, RockState, RockSummary
from pomcp_jax import rng

N, E, S, W, SAMPLE = 0, 1, 2, 3, 4
D5 = RockSample(size=5, num_rocks=3)
INST5 = RockInstance(rock_pos=jnp.array([[1, 1], [3, 2], [4, 4]], jnp.int32),
                     start=jnp.array([0, 2], jnp.int32))


def state(pos, valuable=0, sampled=0, done=False) -> RockState:
    return RockState(pos=jnp.asarray(pos, jnp.int32), valuable=jnp.uint32(valuable),
                     sampled=jnp.uint32(sampled), done=jnp.bool_(done))


def summary(p, net=None, checks=None) -> RockSummary:
    m = len(p)
    return RockSummary(p_valuable=jnp.asarray(p, jnp.float32),
                       net=jnp.asarray(net if net is not None else [0] * m, jnp.int32),
                       checks=jnp.asarray(checks if checks is not None else [0] * m, jnp.int32))


@functools.cache
def _jit(domain: RockSample, name: str):
    return jax.jit(getattr(domain, name))


def step(s, a, inst=INST5, domain=D5, seed=0):
    return _jit(domain, "step")(rng.key(seed), s, jnp.int32(a), inst)


def as_tuple(s):
    return (tuple(np.asarray(s.pos)), int(s.valuable), int(s.sampled), bool(s.done))


# ---- moves and exit ------------------------------------------------------------------------

@pytest.mark.parametrize("action, expected", [(N, (2, 3)), (E, (3, 2)), (S, (2, 1)),
                                              (W, (1, 2))])
def test_moves_change_position_and_cost_nothing(action, expected):
    s, obs, r, done = step(state((2, 2), valuable=0b111), action)
    assert tuple(np.asarray(s.pos)) == expected
    assert (float(r), int(obs), bool(done)) == (0.0, NONE, False)
    assert (int(s.valuable), int(s.sampled)) == (0b111, 0)


def test_north_off_grid_costs_hundred_and_stays():
    s, obs, r, done = step(state((2, 4)), N)
    assert (as_tuple(s), float(r), int(obs), bool(done)) == (((2, 4), 0, 0, False), -100.0,
                                                             NONE, False)


def test_south_off_grid_costs_hundred_and_stays():
    s, _, r, done = step(state((3, 0)), S)
    assert (tuple(np.asarray(s.pos)), float(r), bool(done)) == ((3, 0), -100.0, False)


def test_west_off_grid_costs_hundred_and_stays():
    s, _, r, done = step(state((0, 2)), W)
    assert (tuple(np.asarray(s.pos)), float(r), bool(done)) == ((0, 2), -100.0, False)


def test_east_from_last_column_exits_with_plus_ten():
    s, obs, r, done = step(state((4, 1), valuable=0b101), E)
    assert (float(r), int(obs), bool(done), bool(s.done)) == (10.0, NONE, True, True)
    assert tuple(np.asarray(s.pos)) == (4, 1)


def test_exit_is_the_only_terminal_event():
    keys = rng.split(rng.key(3), 4096)
    k = rng.split(rng.key(4), 4)
    pos = jnp.stack([rng.randint(k[0], 0, 5, (4096,)), rng.randint(k[1], 0, 5, (4096,))], -1)
    acts = rng.randint(k[2], 0, D5.num_actions, (4096,))
    vals = rng.bits(k[3], (4096,)) & 7
    states = RockState(pos=pos, valuable=vals, sampled=vals >> 1,
                       done=jnp.zeros((4096,), bool))
    _, _, r, done = jax.jit(jax.vmap(D5.step, (0, 0, 0, None)))(keys, states, acts, INST5)
    exits = (acts == E) & (pos[:, 0] == 4)
    assert bool(jnp.any(exits))
    np.testing.assert_array_equal(done, exits)
    np.testing.assert_array_equal(r == 10.0, exits | ((r == 10.0) & (acts == SAMPLE)))


def test_done_state_is_absorbing_with_zero_reward():
    s0 = state((4, 4), valuable=0b100, done=True)
    for a in range(D5.num_actions):
        s, obs, r, done = step(s0, a)
        assert (as_tuple(s), int(obs), float(r), bool(done)) == (as_tuple(s0), NONE, 0.0, True)


# ---- sample --------------------------------------------------------------------------------

def test_sample_good_rock_earns_ten_and_makes_it_worthless():
    s, obs, r, done = step(state((3, 2), valuable=0b011), SAMPLE)
    assert (float(r), int(obs), bool(done)) == (10.0, NONE, False)
    assert (int(s.valuable), int(s.sampled)) == (0b001, 0b010)
    _, _, r2, _ = step(s, SAMPLE)
    assert float(r2) == -100.0


def test_sample_bad_rock_costs_ten():
    s, _, r, _ = step(state((1, 1), valuable=0b110), SAMPLE)
    assert float(r) == -10.0
    assert (int(s.valuable), int(s.sampled)) == (0b110, 0b001)


def test_sample_empty_cell_costs_hundred():
    s, _, r, _ = step(state((2, 2), valuable=0b111), SAMPLE)
    assert float(r) == -100.0
    assert as_tuple(s) == ((2, 2), 0b111, 0, False)


def test_sample_sampled_rock_costs_hundred():
    s, _, r, _ = step(state((4, 4), valuable=0b000, sampled=0b100), SAMPLE)
    assert float(r) == -100.0
    assert as_tuple(s) == ((4, 4), 0, 0b100, False)


# ---- checks and the sensor -----------------------------------------------------------------

def test_check_costs_nothing_keeps_state_and_reads_good_or_bad():
    s0 = state((0, 0), valuable=0b010)
    for a in (5, 6, 7):
        s, obs, r, done = step(s0, a, seed=a)
        assert as_tuple(s) == as_tuple(s0)
        assert (float(r), bool(done)) == (0.0, False)
        assert int(obs) in (GOOD, BAD)


def test_check_at_distance_zero_is_exact():
    for seed in range(5):
        _, obs_good, _, _ = step(state((1, 1), valuable=0b001), 5, seed=seed)
        _, obs_bad, _, _ = step(state((1, 1), valuable=0b000), 5, seed=seed)
        assert (int(obs_good), int(obs_bad)) == (GOOD, BAD)


def test_moves_and_sample_observe_none():
    for a in (N, E, S, W, SAMPLE):
        _, obs, _, _ = step(state((1, 1), valuable=0b001), a)
        assert int(obs) == NONE


@pytest.mark.parametrize("h", [20.0, 5.0])
def test_sensor_accuracy_matches_eta(h):
    domain = RockSample(size=12, num_rocks=1, half_efficiency=h)
    inst = RockInstance(rock_pos=jnp.array([[11, 11]], jnp.int32),
                        start=jnp.array([0, 0], jnp.int32))
    agent = np.array([[11, 11], [11, 8], [7, 8], [5, 3], [0, 0]])
    d = np.sqrt(((agent - 11) ** 2).sum(-1))
    eta = (1 + 2.0 ** (-d / h)) / 2
    k = 20000
    keys = rng.split(rng.key(11), k * len(agent) * 2).reshape(2, len(agent), k, 2)

    def reads(valuable, keys):
        def one(key, pos):
            return domain.step(key, state(pos, valuable=valuable), jnp.int32(5), inst)[1]
        return jax.vmap(lambda ks, p: jax.vmap(one, (0, None))(ks, p))(keys, agent)

    for valuable, truth, ks in ((1, GOOD, keys[0]), (0, BAD, keys[1])):
        freq = np.asarray(jax.jit(reads, static_argnums=0)(valuable, ks) == truth).mean(-1)
        tol = 4 * np.sqrt(eta * (1 - eta) / k) + 1e-6
        assert np.all(np.abs(freq - eta) <= tol), (freq, eta)


def test_obs_likelihood_is_eta_for_checks_and_indicator_otherwise():
    s = state((0, 2), valuable=0b010)
    lik = _jit(D5, "obs_likelihood")
    eta = (1 + 2.0 ** (-3.0 / 20.0)) / 2  # rock 1 at (3, 2): distance 3
    np.testing.assert_allclose(float(lik(s, jnp.int32(6), jnp.int32(GOOD), INST5)), eta, 1e-6)
    np.testing.assert_allclose(float(lik(s, jnp.int32(6), jnp.int32(BAD), INST5)), 1 - eta,
                               1e-5)
    assert float(lik(s, jnp.int32(6), jnp.int32(NONE), INST5)) == 0.0
    for a in (N, E, S, W, SAMPLE):
        assert float(lik(s, jnp.int32(a), jnp.int32(NONE), INST5)) == 1.0
        assert float(lik(s, jnp.int32(a), jnp.int32(GOOD), INST5)) == 0.0


# ---- belief summary ------------------------------------------------------------------------

def _enumerate_posterior(readings, m, inst):
    """P(rock i valuable | readings) by summing over all 2^m value vectors (float64)."""
    rocks = np.asarray(inst.rock_pos, float)
    num, den = np.zeros(m), 0.0
    for v in itertools.product([0, 1], repeat=m):
        lik = 0.5 ** m
        for pos, rock, obs in readings:
            eta = (1 + 2.0 ** (-np.linalg.norm(rocks[rock] - pos) / 20.0)) / 2
            lik *= eta if (obs == GOOD) == bool(v[rock]) else 1 - eta
        num += lik * np.array(v)
        den += lik
    return num / den


def test_bayes_summary_update_matches_enumeration():
    readings = [((0, 2), 0, GOOD), ((0, 2), 1, BAD), ((2, 2), 0, GOOD), ((4, 0), 2, GOOD),
                ((2, 2), 1, GOOD), ((1, 0), 0, BAD), ((4, 4), 2, BAD), ((3, 3), 2, GOOD)]
    update = _jit(D5, "update_summary")
    summ = D5.initial_summary(INST5)
    for i, (pos, rock, obs) in enumerate(readings):
        summ = update(summ, state(pos), jnp.int32(5 + rock), jnp.int32(obs), INST5)
        expected = _enumerate_posterior(readings[: i + 1], 3, INST5)
        np.testing.assert_allclose(np.asarray(summ.p_valuable), expected, atol=1e-5)
    np.testing.assert_array_equal(summ.net, [1, 0, 1])
    np.testing.assert_array_equal(summ.checks, [3, 2, 3])


def test_summary_sample_zeroes_the_sampled_rock_and_moves_change_nothing():
    update = _jit(D5, "update_summary")
    summ = summary([0.9, 0.3, 0.6], net=[2, -1, 0], checks=[2, 1, 0])
    after = update(summ, state((3, 2)), jnp.int32(SAMPLE), jnp.int32(NONE), INST5)
    np.testing.assert_allclose(after.p_valuable, [0.9, 0.0, 0.6])
    np.testing.assert_array_equal(after.net, summ.net)
    for a in (N, E, S, W):
        same = update(summ, state((3, 2)), jnp.int32(a), jnp.int32(NONE), INST5)
        np.testing.assert_array_equal(same.p_valuable, summ.p_valuable)
        np.testing.assert_array_equal(same.checks, summ.checks)
    empty = update(summ, state((2, 2)), jnp.int32(SAMPLE), jnp.int32(NONE), INST5)
    np.testing.assert_array_equal(empty.p_valuable, summ.p_valuable)


def test_initial_summary_is_half_with_no_readings():
    summ = D5.initial_summary(INST5)
    np.testing.assert_array_equal(summ.p_valuable, [0.5] * 3)
    np.testing.assert_array_equal(summ.net, [0] * 3)
    np.testing.assert_array_equal(summ.checks, [0] * 3)


def test_summary_from_particles_counts_valuable_unsampled_and_keeps_counters():
    vals = jnp.array([0b011, 0b001, 0b111, 0b000], jnp.uint32)
    particles = RockState(pos=jnp.zeros((4, 2), jnp.int32), valuable=vals,
                          sampled=jnp.full((4,), 0b100, jnp.uint32), done=jnp.zeros(4, bool))
    prior = summary([0.1, 0.1, 0.1], net=[1, 2, 3], checks=[4, 5, 6])
    out = _jit(D5, "summary_from_particles")(particles, prior, INST5)
    np.testing.assert_allclose(out.p_valuable, [0.75, 0.5, 0.0])
    np.testing.assert_array_equal(out.net, [1, 2, 3])
    np.testing.assert_array_equal(out.checks, [4, 5, 6])


def test_sample_from_summary_draws_bernoulli_and_copies_observable_part():
    s = state((3, 2), sampled=0b010, done=False)
    draw = jax.jit(D5.sample_from_summary, static_argnums=4)
    out = draw(rng.key(5), summary([0.8, 0.9, 0.25]), s, INST5, 20000)
    assert out.pos.shape == (20000, 2) and out.valuable.shape == (20000,)
    np.testing.assert_array_equal(out.pos, np.broadcast_to([3, 2], (20000, 2)))
    assert np.all(np.asarray(out.sampled) == 0b010) and not np.any(out.done)
    freq = np.asarray(jnp.mean((out.valuable[:, None] >> jnp.arange(3, dtype=jnp.uint32)) & 1,
                               axis=0))
    np.testing.assert_allclose(freq, [0.8, 0.0, 0.25], atol=4 * np.sqrt(0.25 / 20000))


def test_initial_belief_starts_at_start_with_fair_independent_rocks():
    particles = jax.jit(D5.initial_belief, static_argnums=2)(rng.key(6), INST5, 20000)
    np.testing.assert_array_equal(particles.pos, np.broadcast_to([0, 2], (20000, 2)))
    assert not np.any(particles.sampled) and not np.any(particles.done)
    bits = np.asarray((particles.valuable[:, None] >> jnp.arange(3, dtype=jnp.uint32)) & 1)
    np.testing.assert_allclose(bits.mean(0), 0.5, atol=4 * np.sqrt(0.25 / 20000))
    np.testing.assert_allclose((bits[:, 0] & bits[:, 1]).mean(), 0.25, atol=0.015)
    one = D5.sample_state(rng.key(6), INST5)
    assert one.pos.shape == (2,) and one.valuable.shape == ()


# ---- knowledge -----------------------------------------------------------------------------

def legal(pos, sampled=0):
    return np.asarray(_jit(D5, "legal_actions")(state(pos, sampled=sampled), INST5)).tolist()


def preferred(pos, summ, sampled=0):
    fn = _jit(D5, "preferred_actions")
    return np.asarray(fn(state(pos, sampled=sampled), summ, INST5)).tolist()


def test_legal_moves_stay_on_grid_and_east_always_exits():
    T, F = True, False
    assert legal((0, 0)) == [T, T, F, F, F, T, T, T]
    assert legal((4, 3)) == [T, T, T, T, F, T, T, T]


def test_legal_sample_only_on_unsampled_rock_and_checks_only_unsampled():
    T, F = True, False
    assert legal((4, 4)) == [F, T, T, T, T, T, T, T]
    assert legal((4, 4), sampled=0b101) == [F, T, T, T, F, F, T, F]


def test_preferred_only_samples_a_rock_read_good_more_often():
    mask = preferred((3, 2), summary([0.7, 0.7, 0.5], net=[0, 1, 0], checks=[0, 1, 0]))
    assert mask == [False] * 4 + [True] + [False] * 3


def test_preferred_only_east_when_every_unsampled_rock_reads_bad():
    mask = preferred((2, 2), summary([0.2, 0.1, 0.0], net=[-1, -2, 0], checks=[1, 2, 0]),
                     sampled=0b100)
    assert mask == [False, True] + [False] * 6


def test_preferred_moves_toward_interesting_rocks_and_checks_uncertain_ones():
    summ = summary([0.5, 0.3, 0.0], net=[0, -1, 0], checks=[0, 1, 0])
    T, F = True, False
    # rock 0 at (1,1) interesting; rock 1 net < 0 is not (but still worth a check); 2 sampled
    assert preferred((2, 2), summ, sampled=0b100) == [F, F, T, T, F, T, T, F]
    # rock 0 interesting lies east and north of (0, 0)
    assert preferred((0, 0), summ, sampled=0b100) == [T, T, F, F, F, T, T, F]


def test_preferred_checks_exclude_certain_often_read_or_decided_rocks():
    T, F = True, False
    # from (0, 2): rock 2 lies north, rocks 1 and 2 east, rock 0 south
    summ = summary([1.0, 0.6, 0.6], net=[0, 0, 2], checks=[1, 5, 2])
    assert preferred((0, 2), summ) == [T, T, T, F, F, F, F, F]
    summ = summary([0.0, 0.6, 0.6], net=[0, 0, 1], checks=[1, 4, 3])
    assert preferred((0, 2), summ) == [T, T, T, F, F, F, T, T]


def test_preferred_falls_back_to_legal_when_empty():
    summ = summary([0.5, 0.0, 0.0], net=[0, 0, 0], checks=[5, 0, 0])
    assert preferred((1, 1), summ, sampled=0b110) == legal((1, 1), sampled=0b110)
    assert any(preferred((1, 1), summ, sampled=0b110))


# ---- features ------------------------------------------------------------------------------

D4 = RockSample(size=5, num_rocks=4)
INST4 = RockInstance(rock_pos=jnp.array([[0, 0], [4, 4], [2, 3], [3, 2]], jnp.int32),
                     start=jnp.array([0, 1], jnp.int32))


def feats(summ, s, domain=D4, inst=INST4):
    return {k: np.asarray(v).tolist() for k, v in _jit(domain, "features")(summ, s, inst).items()}


def test_features_distances_and_deltas_are_manhattan_from_agent():
    f = feats(summary([0.5] * 4), state((2, 2)))
    assert f["dist"] == [4, 4, 1, 1]
    assert f["delta_x"] == [-2, 2, 0, 1]
    assert f["delta_y"] == [-2, 2, 1, 0]


def test_min_and_max_dist_hold_for_all_ties_among_unsampled():
    f = feats(summary([0.5] * 4), state((2, 2)))
    assert f["min_dist"] == [False, False, True, True]
    assert f["max_dist"] == [True, True, False, False]
    f = feats(summary([0.5] * 4), state((2, 2), sampled=0b0110))
    assert f["min_dist"] == [False, False, False, True]
    assert f["max_dist"] == [True, False, False, False]
    assert f["sampled"] == [False, True, True, False]


def test_extremes_are_all_false_when_every_rock_is_sampled():
    f = feats(summary([0.0] * 4), state((2, 2), sampled=0b1111))
    for name in ("min_dist", "max_dist", "best_guess", "worst_guess"):
        assert f[name] == [False] * 4
    assert f["num_sampled"] == 100


def test_guess_is_exact_at_tenths_from_a_float_summary():
    f = feats(summary([0.7, 0.8, 1.0, 0.0]), state((2, 2)))
    assert f["guess"] == [70, 80, 100, 0]
    ps = jnp.arange(101, dtype=jnp.float32) / 100.0
    many = jax.jit(jax.vmap(lambda p: D5.features(summary([0.5] * 3).replace(
        p_valuable=jnp.full(3, p)), state((0, 0)), INST5)["guess"][0]))(ps)
    np.testing.assert_array_equal(many, (np.arange(101) // 10) * 10)


def test_guess_is_exact_from_particle_counts_like_seven_of_ten():
    counts = np.array([7, 8, 10, 3])
    vals = sum(((np.arange(10)[:, None] < counts).astype(np.uint32) << np.arange(4))
               .T.astype(np.uint32))
    particles = RockState(pos=jnp.zeros((10, 2), jnp.int32), valuable=jnp.asarray(vals),
                          sampled=jnp.zeros(10, jnp.uint32), done=jnp.zeros(10, bool))
    f = jax.jit(D4.features_from_particles)(particles, summary([0.5] * 4), state((2, 2)), INST4)
    assert np.asarray(f["guess"]).tolist() == [70, 80, 100, 30]


def test_best_and_worst_guess_hold_for_ties_among_unsampled():
    f = feats(summary([0.7, 0.8, 1.0, 0.75]), state((2, 2)))
    assert f["best_guess"] == [False, False, True, False]
    assert f["worst_guess"] == [True, False, False, True]
    f = feats(summary([0.7, 0.8, 0.0, 0.75]), state((2, 2), sampled=0b0100))
    assert f["best_guess"] == [False, True, False, False]
    assert f["worst_guess"] == [True, False, False, True]


@pytest.mark.parametrize("m, expected", [(3, [0, 25, 50, 100]),
                                         (8, [0, 0, 25, 25, 50, 50, 75, 75, 100])])
def test_num_sampled_rounds_percentage_down_to_quarters(m, expected):
    domain = D5 if m == 3 else RockSample.from_options(layout="classic-7x8")
    inst = INST5 if m == 3 else domain.sample_instance(rng.key(0))
    masks = jnp.asarray([(1 << k) - 1 for k in range(m + 1)], jnp.uint32)
    got = jax.jit(jax.vmap(lambda s: domain.features(domain.initial_summary(inst), state(
        (0, 0)).replace(sampled=s), inst)["num_sampled"]))(masks)
    assert np.asarray(got).tolist() == expected


def test_features_have_signature_names_and_dtypes():
    f = _jit(D4, "features")(summary([0.5] * 4), state((2, 2)), INST4)
    assert set(f) == {p.name for p in D4.signature.features}  # jit sorts dict keys
    for name in ("guess", "dist", "delta_x", "delta_y"):
        assert f[name].dtype == jnp.int32 and f[name].shape == (4,)
    for name in ("min_dist", "max_dist", "best_guess", "worst_guess", "sampled"):
        assert f[name].dtype == jnp.bool_ and f[name].shape == (4,)
    assert f["num_sampled"].dtype == jnp.int32 and f["num_sampled"].shape == ()


# ---- parameters, layouts, signature --------------------------------------------------------

def test_attributes_follow_spec():
    d = RockSample.from_options(layout="paper-12x4")
    assert (d.name, d.num_actions, d.num_observations, d.discount, d.reward_range,
            d.max_steps) == ("rocksample", 9, 3, 0.95, 20.0, 89)
    assert d.action_names == ("north", "east", "south", "west", "sample",
                              "check0", "check1", "check2", "check3")
    assert hash(d) == hash(RockSample.from_options(layout="paper-12x4"))


@pytest.mark.parametrize("layout, n, rocks, start, h", [
    ("paper-12x4", 12, [(0, 8), (5, 2), (1, 4), (5, 5)], (0, 6), 5.0),
    ("paper-24x4", 24, [(6, 20), (17, 14), (7, 4), (17, 5)], (0, 18), 5.0),
    ("classic-7x8", 7, [(2, 0), (0, 1), (3, 1), (6, 3), (2, 4), (3, 4), (5, 5), (1, 6)],
     (0, 3), 20.0),
    ("classic-11x11", 11, [(0, 3), (0, 7), (1, 8), (2, 4), (3, 3), (3, 8), (4, 3), (5, 8),
                           (6, 1), (9, 3), (9, 9)], (0, 5), 20.0),
])
def test_named_layouts_are_pinned(layout, n, rocks, start, h):
    d = domains.make("rocksample", layout=layout)
    assert (d.size, d.num_rocks, d.half_efficiency, d.layout) == (n, len(rocks), h, layout)
    for seed in (0, 1):
        inst = d.sample_instance(rng.key(seed))
        assert np.asarray(inst.rock_pos).tolist() == [list(r) for r in rocks]
        assert tuple(np.asarray(inst.start)) == start


def test_half_efficiency_option_overrides_layout():
    d = RockSample.from_options(layout="paper-12x4", half_efficiency=20)
    assert d.half_efficiency == 20.0
    assert RockSample.from_options().layout == "paper-12x4"


def test_random_instances_have_distinct_rocks_off_the_west_start():
    d = RockSample.from_options(size=4, rocks=15)
    assert d.half_efficiency == 20.0
    insts = jax.jit(jax.vmap(d.sample_instance))(rng.split(rng.key(7), 200))
    rocks, start = np.asarray(insts.rock_pos), np.asarray(insts.start)
    assert np.all(start[:, 0] == 0) and set(start[:, 1]) == {0, 1, 2, 3}
    assert np.all((rocks >= 0) & (rocks < 4))
    for r, s in zip(rocks, start):
        cells = {tuple(c) for c in r}
        assert len(cells) == 15 and tuple(s) not in cells


@pytest.mark.parametrize("options, match", [
    ({"size": 0, "rocks": 1}, "size"),
    ({"size": 5, "rocks": 0}, "at least one rock"),
    ({"size": 3, "rocks": 9}, "do not fit"),
    ({"size": 2, "rocks": 4}, "do not fit"),
    ({"size": 1, "rocks": 1}, "do not fit"),
    ({"size": 10, "rocks": 33}, "at most 32"),
    ({"layout": "paper-99x1"}, "paper-12x4, paper-24x4, classic-7x8, classic-11x11"),
    ({"layout": "paper-12x4", "size": 12}, "not both"),
    ({"layout": "paper-12x4", "rocks": 4}, "not both"),
    ({"size": 5}, "both size and rocks"),
    ({"size": 5, "rocks": 3, "half_efficiency": 0}, "half_efficiency"),
    ({"layout": "classic-7x8", "half_efficiency": -1.0}, "half_efficiency"),
])
def test_impossible_parameters_raise_value_error(options, match):
    with pytest.raises(ValueError, match=match):
        RockSample.from_options(**options)
    with pytest.raises(ValueError):
        domains.make("rocksample", **options)


def test_signature_describes_features_and_actions():
    sig = RockSample.from_options(layout="paper-12x4").signature
    assert sig.entities == (("rock", 4),)
    assert sig.value_range("percent") == tuple(range(0, 101, 10))
    assert sig.value_range("distance") == tuple(range(23))
    assert sig.value_range("delta") == tuple(range(-11, 12))
    assert sig.value_range("quarter") == (0, 25, 50, 75, 100)
    assert [(p.name, p.args, p.value) for p in sig.features] == [
        ("guess", ("rock",), "percent"), ("dist", ("rock",), "distance"),
        ("delta_x", ("rock",), "delta"), ("delta_y", ("rock",), "delta"),
        ("min_dist", ("rock",), None), ("max_dist", ("rock",), None),
        ("best_guess", ("rock",), None), ("worst_guess", ("rock",), None),
        ("sampled", ("rock",), None), ("num_sampled", (), "quarter")]
    assert [(a.name, a.action, a.args, a.offset_arg) for a in sig.actions] == [
        ("north", 0, (), False), ("east", 1, (), False), ("south", 2, (), False),
        ("west", 3, (), False), ("exit", 1, (), False), ("sample", 4, ("rock",), False),
        ("check", 5, ("rock",), True)]
    assert [(p.name, p.args) for p in sig.derived] == [("target", ("rock",))]


# ---- jit, vmap, tracing, determinism -------------------------------------------------------

def test_every_public_function_jits_and_vmaps_over_a_batch():
    b, d, inst = 4, D5, INST5
    keys = rng.split(rng.key(9), b)
    states = jax.vmap(lambda k: d.sample_state(k, inst))(keys)
    summs = jax.tree.map(lambda x: jnp.broadcast_to(x, (b,) + x.shape), d.initial_summary(inst))
    acts = jnp.array([0, 4, 5, 7], jnp.int32)
    obs = jnp.array([0, 0, 1, 2], jnp.int32)
    vm = lambda f, axes: jax.jit(jax.vmap(f, axes))
    out = vm(d.step, (0, 0, 0, None))(keys, states, acts, inst)
    assert out[0].pos.shape == (b, 2) and out[1].shape == (b,) and out[2].shape == (b,)
    assert vm(d.obs_likelihood, (0, 0, 0, None))(states, acts, obs, inst).shape == (b,)
    assert vm(d.legal_actions, (0, None))(states, inst).shape == (b, 8)
    assert vm(d.preferred_actions, (0, 0, None))(states, summs, inst).shape == (b, 8)
    assert vm(d.update_summary, (0, 0, 0, 0, None))(summs, states, acts, obs,
                                                     inst).p_valuable.shape == (b, 3)
    particles = vm(lambda k: d.initial_belief(k, inst, 6), 0)(keys)
    assert particles.valuable.shape == (b, 6)
    assert vm(d.summary_from_particles, (0, 0, None))(particles, summs,
                                                      inst).p_valuable.shape == (b, 3)
    drawn = vm(lambda k, su, s: d.sample_from_summary(k, su, s, inst, 5), 0)(keys, summs, states)
    assert drawn.pos.shape == (b, 5, 2)
    assert vm(d.features, (0, 0, None))(summs, states, inst)["guess"].shape == (b, 3)
    assert vm(d.features_from_particles, (0, 0, 0, None))(
        particles, summs, states, inst)["num_sampled"].shape == (b,)
    assert vm(d.sample_instance, 0)(keys).rock_pos.shape == (b, 3, 2)
    assert vm(d.initial_summary, 0)(inst.replace(rock_pos=jnp.broadcast_to(
        inst.rock_pos, (b, 3, 2)), start=jnp.broadcast_to(inst.start, (b, 2)))).net.shape == (b, 3)
    static = jax.jit(RockSample.step, static_argnums=0)
    first = jax.tree.map(lambda x: x[0], states)
    assert int(static(d, keys[0], first, jnp.int32(1), inst)[1]) == NONE


def test_step_and_features_trace_once():
    chex.clear_trace_counter()
    step_fn = jax.jit(chex.assert_max_traces(D5.step, n=1))
    feat_fn = jax.jit(chex.assert_max_traces(D5.features, n=1))
    for seed, pos, a in ((0, (1, 1), 4), (1, (3, 2), 6), (2, (4, 4), 1)):
        s = state(pos, valuable=seed)
        step_fn(rng.key(seed), s, jnp.int32(a), INST5)
        feat_fn(summary([0.1 * seed] * 3, net=[seed] * 3), s, INST5)


def test_same_key_gives_same_result():
    keys = rng.split(rng.key(12), 256)
    s = state((0, 0), valuable=0b101)
    run = jax.jit(jax.vmap(D5.step, (0, None, None, None)))
    a, b = run(keys, s, jnp.int32(7), INST5), run(keys, s, jnp.int32(7), INST5)
    np.testing.assert_array_equal(a[1], b[1])
    assert len(set(np.asarray(a[1]).tolist())) == 2  # different keys do differ
    inst = _jit(D5, "sample_instance")
    np.testing.assert_array_equal(inst(rng.key(3)).rock_pos, inst(rng.key(3)).rock_pos)
    belief = jax.jit(D5.initial_belief, static_argnums=2)
    p1, p2 = belief(rng.key(3), INST5, 64), belief(rng.key(3), INST5, 64)
    np.testing.assert_array_equal(p1.valuable, p2.valuable)
