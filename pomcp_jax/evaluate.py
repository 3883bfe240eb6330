"""Evaluate a planner on many episodes: chunked batched runs, timings, summary statistics.

Used by `pomcp-jax run`, `trace`, `sweep` and `pipeline`. Compilation is timed apart from
running (the first chunk's executable is built ahead with `.lower().compile()`), and the
episodes are cut into chunks of at most `batch`, padded to `batch` with slots that play
nothing, so that one executable serves them all and a progress bar can move. Episode i is
the same whatever the chunking (see `episode.episode_key`).
"""

from __future__ import annotations

import atexit
import dataclasses
import functools
import itertools
import math
import multiprocessing
import os
import platform
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from pomcp_jax import rng
from pomcp_jax.config import PlannerConfig
from pomcp_jax.domain import Domain
from pomcp_jax.episode import EpisodeResult, episode_runner, sample_instances
from pomcp_jax.progress import Progress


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
            **_stats("discounted_return", disc),
            **_stats("undiscounted_return", undisc),
            "steps_mean": float(r.steps.mean()),
            "steps_total": steps,
            "discounted_returns": [round(float(x), 6) for x in disc],
            "depletions": int(r.depletions.sum()),
            "compile_s": self.compile_s,
            "run_s": self.run_s,
            "sims_per_s": self.config.num_simulations * steps / max(self.run_s, 1e-9),
            "devices": len(jax.devices()),
            "workers": self.workers,
            "config": self.config.describe(),
            "versions": versions(),
        }


def _stats(name: str, x: np.ndarray) -> dict[str, float]:
    n = x.shape[0]
    std = float(x.std(ddof=1)) if n > 1 else 0.0
    return {f"{name}_mean": float(x.mean()), f"{name}_std": std,
            f"{name}_stderr": std / math.sqrt(n) if n else float("nan")}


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
             progress: bool = True) -> Evaluation:
    """Plays episodes first_episode .. first_episode + episodes - 1 with `config`.

    Args:
      seed: seeds the instances and the planner; episode i is the same for every `batch`
        and `workers`.
      batch: episodes per jitted call (default: about episodes / (4 * workers), at most 8),
        rounded up to a multiple of the device count.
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
    config = config.validate(domain)
    batch = batch or max(1, min(8, math.ceil(episodes / (4 * workers))))
    devices = len(jax.devices())
    batch = devices * math.ceil(min(batch, episodes) / devices)
    task = functools.partial(_run_chunk, domain, config, seed, batch, first_episode)
    chunks = chunk_sizes(episodes, batch, workers)
    starts = [0, *itertools.accumulate(chunks)][:-1]
    parts: dict[int, tuple] = {}
    with Progress(episodes, "episodes", enabled=progress) as bar:
        if workers == 1:
            for start, size in zip(starts, chunks):
                parts[start] = task(start, size)
                bar.update(size)
        else:
            pool = worker_pool(workers)
            futures = {pool.submit(task, start, size): (start, size)
                       for start, size in zip(starts, chunks)}
            try:
                for future in as_completed(futures):
                    start, size = futures[future]
                    parts[start] = future.result()
                    bar.update(size)
            except BrokenProcessPool:
                _drop_pools()  # a dead pool must not serve the next call
                raise RuntimeError(_WORKERS_DIED) from None
    ordered = [parts[s] for s in starts]
    results = jax.tree_util.tree_map(lambda *xs: np.concatenate(xs), *(p[0] for p in ordered))
    compile_s = max(p[1] for p in ordered)
    run_s = max(p[3] for p in ordered) - min(p[2] for p in ordered)
    return Evaluation(domain=domain, config=config, seed=seed, results=results,
                      compile_s=compile_s, run_s=run_s, workers=workers)


_WORKERS_DIED = (
    "pomcp-jax: the worker processes died before their episodes were done. Spawned workers "
    "re-import the main script: if it plans at import time, put the planning code under "
    "`if __name__ == \"__main__\":`, or pass workers=1")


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


_COMPILED: dict = {}


def _run_chunk(domain: Domain, config: PlannerConfig, seed: int, batch: int,
               first_episode: int, start: int, size: int
               ) -> tuple[EpisodeResult, float, float, float]:
    """Episodes start .. start + size - 1 (size <= batch) as one call of the batch-sized
    executable: (numpy results, compile seconds (0 if cached), start time, end time)."""
    key = rng.key(seed)
    slots = np.arange(batch)
    indices = jnp.asarray(np.where(slots < size, first_episode + start + slots, -1), jnp.int32)
    args = (key, indices, sample_instances(domain, key, indices))
    compile_s = 0.0
    cache_key = (domain, config, batch)
    if cache_key not in _COMPILED:
        t0 = time.perf_counter()
        _COMPILED[cache_key] = episode_runner(domain, config).lower(*args).compile()
        compile_s = time.perf_counter() - t0
    t0 = time.time()
    out = jax.device_get(_COMPILED[cache_key](*args))
    t1 = time.time()
    return jax.tree_util.tree_map(lambda x: x[:size], out), compile_s, t0, t1


def worker_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool of `workers` processes, kept for the life of the program.

    Starting a worker (a fresh interpreter importing JAX) costs seconds, and each worker keeps
    its compiled executables, so a sweep or a comparison pays both once per worker rather
    than once per call. Spawned, not forked: JAX's threads do not survive a fork. One pool
    lives at a time: asking for another size shuts the current one down first, so its
    processes do not linger beside the new ones.
    """
    pool = _POOLS.get(workers)
    if pool is None:
        _drop_pools()
        context = multiprocessing.get_context("spawn")
        cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
        pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_start_worker,
                                   initargs=(context.Value("i", 0), cores, os.getpid()))
        atexit.register(pool.shutdown, cancel_futures=True)
        _POOLS[workers] = pool
    return pool


_POOLS: dict[int, ProcessPoolExecutor] = {}  # the live pool, by size (see `worker_pool`)


def _drop_pools() -> None:
    for pool in _POOLS.values():
        pool.shutdown(wait=False, cancel_futures=True)
    _POOLS.clear()


def _start_worker(started, cores: list[int], parent: int) -> None:
    """Runs in each new worker before it starts XLA: ties it to its parent, then pins it."""
    _exit_with_parent(parent)
    _pin_worker(started, cores)


def _exit_with_parent(parent: int) -> None:
    """Ends this worker when the process `parent` is gone.

    A run or sweep killed by a signal runs no exit handler, and its workers would finish
    their chunk of episodes (minutes at 2^15 simulations) on cores the rerun needs; a watch
    thread notices the new parent id within a second.
    """
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _pin_worker(started, cores: list[int]) -> None:
    """Pins the i-th worker to core i (round robin), before it starts XLA.

    XLA sizes its CPU thread pool from the process's cores and runs independent kernels on
    it; for a search loop run kernel by kernel the hand-offs cost more than they gained (one
    search, 80k simulations/s pinned vs 61k unpinned, measured before whole loops became
    single kernels: `pomcp_jax/xla_flags.py`). Pinned, workers never compete for a core.
    """
    with started.get_lock():
        index = started.value
        started.value += 1
    if cores:
        os.sched_setaffinity(0, {cores[index % len(cores)]})


def default_workers() -> int:
    """One worker process per core on CPU; one process on accelerators."""
    if jax.default_backend() != "cpu":
        return 1
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
