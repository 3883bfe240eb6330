"""The batch path: episodes sharded over several devices, and vmapped lanes, play the episodes
of one device and one lane."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import jax.numpy as jnp
import numpy as np

import domains
from pomcp_jax import rng, xla_flags
from pomcp_jax.config import PlannerConfig
from pomcp_jax.episode import episode_runner, sample_instances

TIGER = domains.make("tiger")
CONFIG = PlannerConfig(num_simulations=32)
SEED, EPISODES = 4, 5


def _episodes(lanes: int) -> tuple[np.ndarray, np.ndarray]:
    """(discounted returns, actions) of EPISODES Tiger episodes on this process's devices,
    `lanes` vmapped at a time, with one padding slot (-1) so that the 6 slots split evenly
    over 1 or 2 devices."""
    key = rng.key(SEED)
    indices = jnp.asarray([*range(EPISODES), -1], jnp.int32)
    runner = episode_runner(TIGER, CONFIG.validate(TIGER), lanes)
    out = runner(key, indices, sample_instances(TIGER, key, indices))
    return np.asarray(out.discounted_return[:EPISODES]), np.asarray(out.actions[:EPISODES])


def test_two_host_devices_play_the_episodes_of_one():
    # A fresh process, since the device count is read when JAX starts its backend; importing
    # pomcp_jax appends its own options to these flags (pomcp_jax/xla_flags.py).
    script = textwrap.dedent("""
        import json, os, sys
        sys.path.insert(0, "tests")
        import test_devices as t  # imports pomcp_jax, which sets its option, first
        import jax
        returns, actions = t._episodes(1)
        print(json.dumps({"devices": len(jax.devices()), "flags": os.environ["XLA_FLAGS"],
                          "returns": returns.tolist(), "actions": actions.tolist()}))
    """)
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2")
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, timeout=300, check=True)
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["devices"] == 2
    assert {f"--{o}" for o in xla_flags.options()} <= set(out["flags"].split())
    returns, actions = _episodes(1)
    np.testing.assert_array_equal(np.asarray(out["returns"], np.float32), returns)
    np.testing.assert_array_equal(np.asarray(out["actions"]), actions)


def test_lanes_1_2_8_play_identical_episodes():
    # 8 lanes > 5 episodes: the whole batch in one vmap, padded inside lax.map
    returns, actions = _episodes(1)
    for lanes in (2, 8):
        other_returns, other_actions = _episodes(lanes)
        np.testing.assert_array_equal(other_returns, returns)
        np.testing.assert_array_equal(other_actions, actions)


def test_evaluate_plays_the_same_episodes_with_any_lanes():
    from pomcp_jax.evaluate import evaluate

    def returns(lanes):
        run = evaluate(TIGER, CONFIG, seed=SEED, episodes=EPISODES, lanes=lanes,
                       progress=False)
        return run.results.discounted_return

    np.testing.assert_array_equal(returns(4), returns(1))
