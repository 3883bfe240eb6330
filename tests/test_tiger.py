"""Tiger: the classic constants, the listening accuracy and the reset after opening."""

import json
import math

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import domains
from domains.tiger import (
    HEAR_LEFT,
    HEAR_RIGHT,
    LEFT,
    LISTEN,
    NONE,
    OPEN_LEFT,
    OPEN_RIGHT,
    RIGHT,
    Tiger,
    TigerState,
    TigerSummary,
)
from pomcp_jax import cli, rng

T = Tiger()
INST = T.sample_instance(rng.key(0))
N = 20000
STEP_MANY = jax.jit(jax.vmap(T.step, in_axes=(0, 0, 0, None)))


def keys(n, seed=0):
    return rng.split(rng.key(seed), n)


def step_many(tiger, action, n=N, seed=0):
    return STEP_MANY(keys(n, seed), TigerState(tiger=jnp.full(n, tiger, jnp.int32)),
                     jnp.full(n, action), INST)


def assert_binomial(count, n, p):
    sigma = math.sqrt(n * p * (1 - p))
    assert abs(count - n * p) <= 4 * sigma + 1e-9, (count, n * p, sigma)


def test_classic_constants():
    assert domains.make("tiger") == Tiger.from_options() == T
    assert (T.name, T.num_actions, T.num_observations) == ("tiger", 3, 3)
    assert T.discount == 0.95 and T.reward_range == 110.0 and T.signature is None
    assert T.max_steps == 89 and 0.95**T.max_steps >= 0.01 > 0.95 ** (T.max_steps + 1)
    assert T.action_names == ("listen", "open-left", "open-right")


def test_listen_costs_one_and_keeps_the_tiger():
    for tiger in (LEFT, RIGHT):
        s, obs, r, done = step_many(tiger, LISTEN, n=256)
        assert np.all(r == -1.0) and np.all(s.tiger == tiger) and not np.any(done)
        assert set(np.unique(obs)) <= {HEAR_LEFT, HEAR_RIGHT}


def test_listen_hears_the_tiger_side_with_probability_0_85():
    for tiger, heard in ((LEFT, HEAR_LEFT), (RIGHT, HEAR_RIGHT)):
        _, obs, _, _ = step_many(tiger, LISTEN)
        assert_binomial(int(np.sum(obs == heard)), N, 0.85)


@pytest.mark.parametrize("tiger, action, reward", [
    (LEFT, OPEN_LEFT, -100.0), (RIGHT, OPEN_RIGHT, -100.0),
    (LEFT, OPEN_RIGHT, 10.0), (RIGHT, OPEN_LEFT, 10.0)])
def test_opening_the_tiger_door_costs_100_and_the_other_gains_10(tiger, action, reward):
    _, obs, r, done = step_many(tiger, action, n=256)
    assert np.all(r == reward) and np.all(obs == NONE) and not np.any(done)


def test_opening_a_door_resets_the_tiger_uniformly():
    for tiger in (LEFT, RIGHT):
        s, *_ = step_many(tiger, OPEN_LEFT, seed=tiger)
        assert_binomial(int(np.sum(s.tiger == LEFT)), N, 0.5)


def test_initial_state_and_belief_are_uniform():
    belief = T.initial_belief(rng.key(1), INST, N)
    assert belief.tiger.shape == (N,) and belief.tiger.dtype == jnp.int32
    assert_binomial(int(np.sum(belief.tiger == LEFT)), N, 0.5)
    starts = jax.vmap(T.sample_state, in_axes=(0, None))(keys(N, 2), INST)
    assert_binomial(int(np.sum(starts.tiger == LEFT)), N, 0.5)
    assert float(T.initial_summary(INST).p_left) == 0.5


def test_obs_likelihood_is_0_85_for_the_right_side_and_one_zero_after_opening():
    lik = jax.jit(T.obs_likelihood)
    left = TigerState(tiger=jnp.int32(LEFT))
    assert float(lik(left, LISTEN, HEAR_LEFT, INST)) == pytest.approx(0.85)
    assert float(lik(left, LISTEN, HEAR_RIGHT, INST)) == pytest.approx(0.15)
    assert float(lik(left, LISTEN, NONE, INST)) == 0.0
    assert float(lik(left, OPEN_RIGHT, NONE, INST)) == 1.0
    assert float(lik(left, OPEN_RIGHT, HEAR_LEFT, INST)) == 0.0


def test_summary_update_is_bayes_after_listening_and_half_after_opening():
    update = jax.jit(T.update_summary)
    s = TigerState(tiger=jnp.int32(LEFT))
    p = TigerSummary(p_left=jnp.float32(0.5))
    p = update(p, s, LISTEN, HEAR_LEFT, INST)
    assert float(p.p_left) == pytest.approx(0.85)
    p = update(p, s, LISTEN, HEAR_LEFT, INST)
    assert float(p.p_left) == pytest.approx(0.85**2 / (0.85**2 + 0.15**2))
    p = update(p, s, LISTEN, HEAR_RIGHT, INST)
    assert float(p.p_left) == pytest.approx(0.85, rel=1e-5)
    assert float(update(p, s, OPEN_LEFT, NONE, INST).p_left) == 0.5


def test_summary_from_particles_and_sample_from_summary_round_trip():
    parts = TigerState(tiger=jnp.array([LEFT, LEFT, RIGHT, LEFT], jnp.int32))
    assert float(T.summary_from_particles(parts, T.initial_summary(INST), INST).p_left) == 0.75
    drawn = jax.jit(T.sample_from_summary, static_argnums=4)(
        rng.key(3), TigerSummary(p_left=jnp.float32(0.3)), parts, INST, N)
    assert drawn.tiger.shape == (N,)
    assert_binomial(int(np.sum(drawn.tiger == LEFT)), N, 0.3)


def test_every_action_is_legal_and_the_preferred_ones_are_the_hand_policy():
    s = TigerState(tiger=jnp.int32(RIGHT))
    assert T.legal_actions(s, INST).tolist() == [True, True, True]
    for p_left, want in ((0.5, [True, False, False]), (0.94, [True, False, False]),
                         (0.97, [False, False, True]), (0.03, [False, True, False])):
        summary = TigerSummary(p_left=jnp.float32(p_left))
        assert T.preferred_actions(s, summary, INST).tolist() == want, p_left
    assert T.features(T.initial_summary(INST), s, INST) == {}


def test_public_functions_vmap_and_same_key_same_result():
    def everything(key):
        s = T.sample_state(key, INST)
        nxt, obs, r, done = T.step(key, s, rng.randint(key, 0, 3), INST)
        summ = T.update_summary(T.initial_summary(INST), s, LISTEN, obs, INST)
        return (nxt, obs, r, done, summ, T.obs_likelihood(nxt, LISTEN, obs, INST),
                T.legal_actions(nxt, INST), T.preferred_actions(nxt, summ, INST),
                T.summary_from_particles(T.initial_belief(key, INST, 8), summ, INST),
                T.sample_from_summary(key, summ, nxt, INST, 4))

    ks = keys(16, 4)
    batched = jax.jit(jax.vmap(everything))(ks)
    chex.assert_trees_all_close(batched, jax.lax.map(everything, ks))
    chex.assert_trees_all_equal(batched, jax.jit(jax.vmap(everything))(ks))
    assert len(np.unique(batched[2])) > 1  # different keys, different outcomes


def test_step_traces_once():
    @jax.jit
    @chex.assert_max_traces(n=1)
    def step(key, state, action):
        return T.step(key, state, action, INST)

    s = T.sample_state(rng.key(0), INST)
    for t in range(4):
        s, *_ = step(rng.key(t), s, jnp.int32(t % 3))


def test_default_run_plans_near_the_hand_policy(tmp_path, capsys):
    """`run --domain tiger --sims 4096 --episodes 8 --seed 0` (the issue's command): the hand
    policy (listen until one side leads by 2) returns 18.99 ± 30.42; uniform rollouts gave
    -68.25 here. With the domain's rollouts the run measured +25.40 ± 8.12."""
    out = tmp_path / "tiger.json"
    code = cli.main(["run", "--domain", "tiger", "--sims", "4096", "--episodes", "8",
                     "--seed", "0", "--no-progress", "--json", str(out)])
    assert code == 0
    summary = json.loads(out.read_text())
    assert summary["config"]["rollout_knowledge"] == "preferred"
    assert summary["discounted_return_mean"] > 19.0 - 9.0, summary["discounted_return_mean"]
