"""Evaluate a planner on many episodes: chunked batched runs, timings, summary statistics.

Used by `pomcp-jax run`, `trace`, `sweep` and `pipeline`; the worker processes that spread
the chunks over the cores live in `pomcp_jax.workers`. Compilation is timed apart from
running (the first chunk's executable is built ahead with `.lower().compile()`), and the
episodes are cut into chunks of at most `batch`, padded to `batch` with slots that play
nothing, so that one executable serves them all and a progress bar can move. Episode i is
the same whatever the chunking (see `episode.episode_key`).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import platform
import time
from concurrent.futures import as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from pomcp_jax import distributed, rng, stats
from pomcp_jax import workers as workers_
from pomcp_jax.config import PlannerConfig
from pomcp_jax.domain import Domain
from pomcp_jax.episode import EpisodeResult, default_lanes, episode_runner, sample_instances
from pomcp_jax.progress import Progress
from pomcp_jax.workers import default_workers, worker_pool

__all__ = ["Evaluation", "chunk_sizes", "compiled_episodes", "default_workers", "evaluate",
           "versions", "worker_pool"]


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """The outcome of `evaluate`: per-episode results (numpy, leading axis E) and timings."""

    domain: Domain
    config: PlannerConfig
    seed: int
    results: EpisodeResult
    compile_s: float
    run_s: float
    workers: int = 1

    def summary(self) -> dict[str, Any]:
        """The JSON-ready summary (also what `pomcp-jax run --json` writes)."""
        r = self.results
        n = int(r.steps.shape[0])
        disc, undisc = r.discounted_return.astype(float), r.undiscounted_return.astype(float)
        steps = int(r.steps.sum())
        return {
            "domain": self.domain.name,
            "domain_params": {f.name: getattr(self.domain, f.name)
                              for f in dataclasses.fields(self.domain)},
            "episodes": n,
            "sims": self.config.num_simulations,
            "particles": self.config.num_particles,
            "seed": self.seed,
            **stats.summary("discounted_return", disc),
            **stats.summary("undiscounted_return", undisc),
            "steps_mean": float(r.steps.mean()),
            "steps_total": steps,
            "discounted_returns": [round(float(x), 6) for x in disc],
            "depletions": int(r.depletions.sum()),
            "compile_s": self.compile_s,
            "run_s": self.run_s,
            "sims_per_s": self.config.num_simulations * steps / max(self.run_s, 1e-9),
            "devices": len(jax.local_devices()),
            "workers": self.workers,
            "processes": jax.process_count(),
            "config": self.config.describe(),
            "versions": versions(),
        }


def versions() -> dict[str, str]:
    """Versions of everything that can change the numbers."""
    import clingo

    import pomcp_jax

    return {"pomcp_jax": pomcp_jax.__version__, "jax": jax.__version__,
            "jaxlib": jax.lib.__version__ if hasattr(jax.lib, "__version__") else "",
            "numpy": np.__version__, "clingo": clingo.__version__,
            "python": platform.python_version(), "backend": jax.default_backend()}


def evaluate(domain: Domain, config: PlannerConfig, *, seed: int, episodes: int,
             batch: int | None = None, first_episode: int = 0, workers: int = 1,
             lanes: int | None = None, progress: bool = True) -> Evaluation:
    """Plays episodes first_episode .. first_episode + episodes - 1 with `config`.

    Args:
      seed: seeds the instances and the planner; episode i is the same for every `batch`
        and `workers`.
      batch: episodes per jitted call, rounded up to a multiple of lanes x devices
        (default: lanes x devices where there are several lanes -- an accelerator's 64 --,
        else about episodes / (4 * workers), at most 8, so that the workers' chunks stay
        small towards the end).
      lanes: episodes vmapped together per device (default `episode.default_lanes()`: 1 on
        CPU, 64 on accelerators). The episodes are the same for every `lanes`.
      workers: processes to spread the chunks over, each pinned to one core. On CPU, XLA
        runs one executable on one thread even with several host devices, so processes are
        how a run uses every core (measured on 2 cores at 2^12 simulations, 50 episodes:
        514k-615k simulations/s with 2 workers, 287k-297k with one, pinned).
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    if batch is not None and batch < 1:
        raise ValueError(f"batch must be >= 1, got {batch}")
    if lanes is not None and lanes < 1:
        raise ValueError(f"lanes must be >= 1, got {lanes}")
    config = config.validate(domain)
    run = _evaluate_processes if jax.process_count() > 1 else _evaluate_here
    return run(domain, config, seed=seed, episodes=episodes, batch=batch,
               first_episode=first_episode, workers=workers, lanes=lanes, progress=progress)


def _evaluate_here(domain: Domain, config: PlannerConfig, *, seed: int, episodes: int,
                   batch: int | None, first_episode: int, workers: int, lanes: int | None,
                   progress: bool) -> Evaluation:
    """`evaluate` in this process (with its worker pool)."""
    lanes = lanes or default_lanes()
    step = lanes * len(jax.local_devices())  # a call's batch fills every lane of every device
    if batch is None:
        batch = step if lanes > 1 else max(1, min(8, math.ceil(episodes / (4 * workers))))
    batch = step * math.ceil(min(batch, episodes) / step)
    task = functools.partial(_run_chunk, domain, config, seed, batch, lanes, first_episode)
    chunks = chunk_sizes(episodes, batch, workers)
    starts = [0, *itertools.accumulate(chunks)][:-1]
    parts: dict[int, tuple] = {}
    with Progress(episodes, "episodes", enabled=progress) as bar:
        if workers == 1:
            for start, size in zip(starts, chunks):
                parts[start] = task(start, size)
                bar.update(size)
        else:
            pool = workers_.worker_pool(workers)
            futures = {pool.submit(task, start, size): (start, size)
                       for start, size in zip(starts, chunks)}
            try:
                for future in as_completed(futures):
                    start, size = futures[future]
                    parts[start] = future.result()
                    bar.update(size)
            except BrokenProcessPool:
                workers_.drop_pools()  # a dead pool must not serve the next call
                raise RuntimeError(workers_.WORKERS_DIED) from None
    ordered = [parts[s] for s in starts]
    results = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs), *(p[0] for p in ordered))
    compile_s = max(p[1] for p in ordered)
    run_s = max(p[3] for p in ordered) - min(p[2] for p in ordered)
    return Evaluation(domain=domain, config=config, seed=seed, results=results,
                      compile_s=compile_s, run_s=run_s, workers=workers)


def _evaluate_processes(domain: Domain, config: PlannerConfig, *, seed: int, episodes: int,
                        first_episode: int, **options) -> Evaluation:
    """`evaluate` in a multi-process run (`pomcp_jax.distributed`): this process plays its
    slice of the episodes, then every process gathers all of them in episode order; the
    times are the slowest process's."""
    if episodes < jax.process_count():
        raise ValueError(f"{episodes} episodes cannot be shared by {jax.process_count()} "
                         f"processes: give at least one episode per process")
    first, size = distributed.process_slice(episodes)
    mine = _evaluate_here(domain, config, seed=seed, episodes=size,
                          first_episode=first_episode + first, **options)
    compile_s, run_s = distributed.gather_max(mine.compile_s, mine.run_s)
    return dataclasses.replace(mine, results=distributed.gather(mine.results, episodes),
                               compile_s=compile_s, run_s=run_s)


def chunk_sizes(episodes: int, batch: int, workers: int) -> list[int]:
    """Episodes per chunk, in order: `batch` at a time, smaller towards the end.

    One worker takes full chunks. Several take chunks of about remaining / (2 * workers),
    at most `batch`, so the last ones are small and the workers finish together rather than
    one idling while another plays a whole chunk (guided scheduling; a chunk's padding slots
    play nothing, so a small chunk costs only its own episodes).
    """
    sizes, left = [], episodes
    while left:
        share = left if workers == 1 else math.ceil(left / (2 * workers))
        sizes.append(min(batch, share))
        left -= sizes[-1]
    return sizes


@functools.lru_cache(maxsize=32)  # the bound of episode_runner's cache
def compiled_episodes(domain: Domain, config: PlannerConfig, batch: int, lanes: int):
    """`episode_runner(domain, config, lanes)` compiled for `batch` episodes, and the
    seconds that took: compiled ahead (`.lower().compile()`) so that `evaluate` times compiling apart
    from running. Lowering reads only the arguments' shapes, so a dummy chunk serves."""
    key = rng.key(0)
    indices = jnp.zeros(batch, jnp.int32)
    t0 = time.perf_counter()
    executable = episode_runner(domain, config, lanes).lower(
        key, indices, sample_instances(domain, key, indices)).compile()
    return executable, time.perf_counter() - t0


def _run_chunk(domain: Domain, config: PlannerConfig, seed: int, batch: int, lanes: int,
               first_episode: int, start: int, size: int
               ) -> tuple[EpisodeResult, float, float, float]:
    """Episodes start .. start + size - 1 (size <= batch) as one call of the batch-sized
    executable: (numpy results, compile seconds (0 if cached), start time, end time)."""
    key = rng.key(seed)
    slots = np.arange(batch)
    indices = jnp.asarray(np.where(slots < size, first_episode + start + slots, -1), jnp.int32)
    args = (key, indices, sample_instances(domain, key, indices))
    misses = compiled_episodes.cache_info().misses
    executable, compile_s = compiled_episodes(domain, config, batch, lanes)
    if compiled_episodes.cache_info().misses == misses:
        compile_s = 0.0  # compiled by an earlier chunk or call
    t0 = time.time()
    out = jax.device_get(executable(*args))
    t1 = time.time()
    return jax.tree_util.tree_map(lambda x: x[:size], out), compile_s, t0, t1
