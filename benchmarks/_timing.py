"""Shared helpers of the benchmarks: jitted root searches and best-of-N timing."""

from __future__ import annotations

import os
import resource
import time

import jax
import jax.numpy as jnp
import numpy as np

import domains
from pomcp_jax import rng
from pomcp_jax.config import PlannerConfig
from pomcp_jax.episode import sample_instances
from pomcp_jax.search import search


def pin_to_one_core(enabled: bool = True) -> str:
    """Pins this process to one core, as `evaluate`'s worker processes are, before JAX starts.

    Unpinned, XLA spreads a search's loop bodies over every core of the machine, which costs
    more than it gains (see pomcp_jax.workers._pin_worker); pinned, a figure is per core.
    Returns a description for the benchmark's header.
    """
    if not enabled or not hasattr(os, "sched_setaffinity"):
        return f"unpinned ({os.cpu_count()} cores)"
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    return f"pinned to core {core}"


def first_step(domain, seed: int = 0):
    """(instance, real state) of the domain's first real step for `seed`."""
    key = rng.key(seed)
    instance = domain.sample_instance(key)
    return instance, domain.sample_state(rng.fold_in(key, 1), instance)


def root_search_fn(domain, config: PlannerConfig, seed: int = 0):
    """(jitted `key -> tree` over the domain's first real step, its root particles)."""
    config = config.validate(domain)
    key = rng.key(seed)
    instance, state = first_step(domain, seed)
    particles = domain.initial_belief(rng.fold_in(key, 2), instance, config.num_particles)
    summary = domain.initial_summary(instance)
    fn = jax.jit(lambda k: search(k, domain, config, instance, particles, state, summary))
    return fn


def batched_search_fn(domain, config, lanes: int, batch: int = 64):
    """(jitted `() -> num_nodes[batch]`) `batch` root searches of `batch` instances, `lanes`
    vmapped at a time."""
    config = config.validate(domain)

    key = rng.key(0)
    instances = sample_instances(domain, key, jnp.arange(batch))

    def one(args):
        k, instance = args
        state = domain.sample_state(rng.fold_in(k, 1), instance)
        particles = domain.initial_belief(rng.fold_in(k, 2), instance, config.num_particles)
        return search(k, domain, config, instance, particles, state,
                      domain.initial_summary(instance)).num_nodes

    keys = jax.vmap(rng.fold_in, in_axes=(None, 0))(key, jnp.arange(batch))
    if lanes == 1:  # as the CPU episode runner does: a plain map, no size-1 vmap
        return jax.jit(lambda: jax.lax.map(one, (keys, instances)))
    return jax.jit(lambda: jax.lax.map(one, (keys, instances), batch_size=lanes))


def compile_and_best(fn, *args, repeats: int = 3) -> tuple[float, float]:
    """(compile seconds, best run seconds over `repeats`) of a jitted function."""
    compiled, compile_s = compile_timed(fn, *args)
    return compile_s, best_run(compiled, *args, repeats=repeats)


def compile_timed(fn, *args):
    """(the compiled executable of a jitted function for `args`, compile seconds)."""
    t0 = time.perf_counter()
    compiled = fn.lower(*args).compile()
    return compiled, time.perf_counter() - t0


def best_run(compiled, *args, repeats: int = 3) -> float:
    """The best of `repeats` run seconds of a compiled executable."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        best = min(best, time.perf_counter() - t0)
    return best


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def paper_12x4():
    return domains.make("rocksample", layout="paper-12x4")


def side_by_side(domain, configs: dict[str, PlannerConfig], repeats: int) -> None:
    """Prints compile and best-of-`repeats` seconds of one root search per config, the
    ratio to the config named "plain" and the mean descent length. The variants run in
    turn inside each repeat, so that machine noise hits them alike."""
    compiled = {}
    for name, config in configs.items():
        fn = root_search_fn(domain, config)
        t0 = time.perf_counter()
        compiled[name] = (fn.lower(rng.key(1)).compile(), time.perf_counter() - t0)
    best = {name: float("inf") for name in compiled}
    for _ in range(repeats):
        for name, (fn, _) in compiled.items():
            t0 = time.perf_counter()
            jax.block_until_ready(fn(rng.key(1)))
            best[name] = min(best[name], time.perf_counter() - t0)
    for name, (fn, compile_s) in compiled.items():
        sims = configs[name].num_simulations
        print(f"{sims:>6} {name:>14} {compile_s:>9.2f} {best[name]:>8.3f} "
              f"{sims / best[name]:>10,.0f} {best[name] / best['plain']:>7.2f}x "
              f"{descent_length(fn(rng.key(1))):>7.2f}")


def side_by_side_header() -> str:
    return (f"{'sims':>6} {'variant':>14} {'compile s':>9} {'best s':>8} {'sims/s':>10} "
            f"{'vs plain':>8} {'descent':>7}")


def descent_length(tree) -> float:
    """Tree edges per simulation. A simulation takes one edge out of every node on its path
    (`node_visits` counts those), the root's included: sum of N(h) over N(root)."""
    visits = np.asarray(tree.node_visits)
    return float(visits.sum() / visits[0])
