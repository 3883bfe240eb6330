"""Whole episodes (plan, act, observe, update) as one jitted function, batched and sharded.

`run_episode` is a `while_loop` over real steps of one episode; `run_episodes` maps it over
an episode axis (vmapped `lanes` at a time: see `default_lanes`) and, when JAX sees several
devices (GPUs, hosts, or CPU cores exposed with
`--xla_force_host_platform_device_count`), shards that axis over them with `jax.shard_map`.
Episode i's randomness comes from `episode_key(seed_key, i)` only, so results do not depend
on how episodes are chunked or sharded, and two configs run on the same seed see the same
instances and the same initial states (paired comparisons).
"""

from __future__ import annotations

import functools
from typing import Any

import chex
import jax
import jax.numpy as jnp
import numpy as np

from pomcp_jax import belief, prior, rng
from pomcp_jax.action_selection import best_action
from pomcp_jax.config import PlannerConfig
from pomcp_jax.domain import Domain, Instance
from pomcp_jax.search import search

_INSTANCE_TAG = 0x1A2B3C4D


@chex.dataclass(frozen=True)
class EpisodeResult:
    """One episode (add a leading axis E for a batch). T = domain.max_steps.

    Attributes:
      discounted_return, undiscounted_return: float32[].
      steps: int32[] real steps taken.
      depletions: int32[] particle depletions (belief rebuilt from the summary).
      actions, observations: int32[T], -1 after the last step.
      rewards: float32[T], 0 after the last step.
      features: the root features of every step (dict of [T, ...] arrays), or {} unless
        `config.record_features`.
      states: the real state before every step (a State with leading axis T, for labellers
        that need the observable part, e.g. the agent's cell), or {} unless
        `config.record_features`.
    """

    discounted_return: jax.Array
    undiscounted_return: jax.Array
    steps: jax.Array
    depletions: jax.Array
    actions: jax.Array
    observations: jax.Array
    rewards: jax.Array
    features: dict
    states: Any


def episode_key(seed_key: rng.Key, index: jax.Array | int) -> rng.Key:
    """The key of episode `index` of a run seeded with `seed_key`."""
    return rng.fold_in(seed_key, index)


def sample_instances(domain: Domain, seed_key: rng.Key, indices: jax.Array) -> Instance:
    """The scenarios of episodes `indices` (int32[E]): a batched Instance."""
    instance_key = rng.fold_in(seed_key, _INSTANCE_TAG)
    keys = jax.vmap(rng.fold_in, in_axes=(None, 0))(instance_key, indices)
    return jax.vmap(domain.sample_instance)(keys)


def run_episode(key: rng.Key, domain: Domain, config: PlannerConfig, instance: Instance,
                play: jax.Array | bool = True) -> EpisodeResult:
    """Plays one episode to termination or `domain.max_steps`. Unbatched.

    `play` (bool[]) False returns at once with no step taken: the padding slots of a batch.
    """
    k_state, k_belief, k_run = rng.split(key, 3)
    horizon = domain.max_steps
    state = domain.sample_state(k_state, instance)
    particles = domain.initial_belief(k_belief, instance, config.num_particles)
    summary = domain.initial_summary(instance)
    features, states = {}, {}
    if config.record_features:
        root = domain.features(summary, state, instance)
        features = {k: jnp.zeros((horizon,) + v.shape, v.dtype) for k, v in root.items()}
        states = jax.tree_util.tree_map(lambda x: jnp.zeros((horizon,) + x.shape, x.dtype),
                                        state)
    init = {
        "t": jnp.zeros((), jnp.int32), "state": state, "particles": particles, "summary": summary,
        "done": ~jnp.asarray(play, bool), "discounted": jnp.zeros((), jnp.float32),
        "undiscounted": jnp.zeros((), jnp.float32), "weight": jnp.ones((), jnp.float32),
        "depletions": jnp.zeros((), jnp.int32),
        "actions": jnp.full((horizon,), -1, jnp.int32),
        "observations": jnp.full((horizon,), -1, jnp.int32),
        "rewards": jnp.zeros((horizon,), jnp.float32), "features": features, "states": states,
    }

    def running(c):
        return ~c["done"] & (c["t"] < horizon)

    def act(c):
        t, state, summary = c["t"], c["state"], c["summary"]
        once = functools.partial(_once, t >= 0)  # see `_once`
        k_search, k_act, k_step, k_update = once(rng.split(rng.fold_in(k_run, t), 4))
        root_summary = once(domain.summary_from_particles(c["particles"], summary, instance))
        tree = search(k_search, domain, config, instance, c["particles"], state,
                      root_summary)
        allowed = prior.allowed_actions(domain, config.tree_knowledge, state, instance)
        action = once(best_action(k_act, tree, allowed))
        next_state, obs, reward, done = once(domain.step(k_step, state, action, instance))
        next_summary = once(domain.update_summary(summary, state, action, obs, instance))
        particles, depleted = belief.update(k_update, domain, instance, c["particles"],
                                            action, obs, next_summary, next_state, done)
        recorded, states = c["features"], c["states"]
        if config.record_features:
            root = domain.features(root_summary, state, instance)
            recorded = {k: recorded[k].at[t].set(root[k]) for k in recorded}
            states = jax.tree_util.tree_map(lambda buf, x: buf.at[t].set(x), states, state)
        return {
            "t": t + 1, "state": next_state, "particles": particles, "summary": next_summary,
            "done": done,
            "discounted": c["discounted"] + c["weight"] * reward,
            "undiscounted": c["undiscounted"] + reward,
            "weight": c["weight"] * domain.discount,
            "depletions": c["depletions"] + depleted.astype(jnp.int32),
            "actions": c["actions"].at[t].set(action),
            "observations": c["observations"].at[t].set(obs),
            "rewards": c["rewards"].at[t].set(reward), "features": recorded, "states": states,
        }

    c = jax.lax.while_loop(running, act, init)
    return EpisodeResult(
        discounted_return=c["discounted"], undiscounted_return=c["undiscounted"],
        steps=c["t"], depletions=c["depletions"], actions=c["actions"],
        observations=c["observations"], rewards=c["rewards"], features=c["features"],
        states=c["states"],
    )


def _once(always: jax.Array, x):
    """`x`, with XLA kept from copying its computation into each fusion that reads it.

    XLA copies a cheap producer into every fusion that consumes it, which inside the search
    loop saves kernel launches. In the code that runs once per real step (keys, best
    action, real step, summaries) it only multiplies compile time: copied, that part is 5557
    of the legal runner's 9657 fused instructions at 2^12 and the runner compiles in
    3.1-3.5 s; behind these loops it is 1429 of 5521, compiled in 2.5-2.7 s. A loop of one
    trip that XLA cannot count is a boundary it does not fuse across; optimization barriers
    are removed by XLA:CPU before fusion. `always` is a traced True (the step counter >= 0):
    the loop then runs once and returns `x`.
    """
    def body(c):
        _, x, _ = c
        return x, x, jnp.zeros((), bool)

    zeros = jax.tree_util.tree_map(jnp.zeros_like, x)
    return jax.lax.while_loop(lambda c: c[2], body, (zeros, x, always))[0]


def _run_batch(domain: Domain, config: PlannerConfig, lanes: int, seed_key: rng.Key,
               indices: jax.Array, instances: Instance) -> EpisodeResult:
    keys = jax.vmap(episode_key, in_axes=(None, 0))(seed_key, indices)

    def one(args):
        key, instance, play = args
        return run_episode(key, domain, config, instance, play)

    args = (keys, instances, indices >= 0)
    if lanes == 1:  # a plain scan: `batch_size=1` would still trace the episode under vmap
        return jax.lax.map(one, args)
    return jax.lax.map(one, args, batch_size=lanes)


def default_lanes() -> int:
    """Episodes vmapped together per device: 1 on CPU, 64 on accelerators.

    On CPU a vmapped search turns every tree read and write into a batched gather/scatter
    and waits for its slowest lane; measured on paper-12x4 at 1024 simulations, 4 lanes ran
    at a quarter of the per-episode speed of 1 lane. Accelerators need the lanes.
    """
    return 1 if jax.default_backend() == "cpu" else 64


@functools.lru_cache(maxsize=32)
def episode_runner(domain: Domain, config: PlannerConfig, lanes: int | None = None):
    """The jitted `(seed_key, indices int32[E], instances[E]) -> EpisodeResult[E]`.

    An index of -1 marks a padding slot: nothing is played there (its result is
    meaningless), so padding a batch to a fixed size costs no search. Episodes run `lanes`
    at a time (vmapped) in a loop on each device; with more than one device the episode axis
    is sharded over a 1-D mesh, so E must be a multiple of the device count (`run_episodes`
    and `evaluate` pad for you).
    """
    devices = jax.local_devices()  # a multi-process run gives each process its own episodes
    fn = functools.partial(_run_batch, domain, config, lanes or default_lanes())
    if len(devices) > 1:
        mesh = jax.sharding.Mesh(np.array(devices), ("episodes",))
        spec = jax.sharding.PartitionSpec("episodes")
        fn = jax.shard_map(fn, mesh=mesh, in_specs=(jax.sharding.PartitionSpec(), spec, spec),
                           out_specs=spec, check_vma=False)
    return jax.jit(fn)


def run_episodes(key: rng.Key, domain: Domain, instances: Instance, config: PlannerConfig,
                 indices: jax.Array | None = None) -> EpisodeResult:
    """Plays one episode per instance (leading axis E) in one jitted, sharded call.

    Args:
      key: the run's seed key (uint32[2]).
      domain: static domain.
      instances: Instance with leading axis E (e.g. from `sample_instances`).
      config: PlannerConfig (validated here).
      indices: int32[E] episode indices (default 0..E-1); episode i always gets the same key.

    Returns:
      EpisodeResult with leading axis E.
    """
    config = config.validate(domain)
    leaves = jax.tree_util.tree_leaves(instances)
    if indices is None:
        if not leaves:
            raise ValueError("instances without arrays need explicit episode indices")
        indices = jnp.arange(leaves[0].shape[0], dtype=jnp.int32)
    indices = jnp.asarray(indices, jnp.int32)
    num = indices.shape[0]
    devices = len(jax.local_devices())
    pad = (-num) % devices
    if pad:
        indices = jnp.concatenate([indices, jnp.full((pad,), -1, jnp.int32)])
        instances = jax.tree_util.tree_map(
            lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], pad, axis=0)]), instances)
    out = episode_runner(domain, config)(key, indices, instances)
    return jax.tree_util.tree_map(lambda x: x[:num], out)
