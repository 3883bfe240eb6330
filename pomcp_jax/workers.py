"""The worker processes `evaluate` spreads its chunks over: one pool, pinned, tied to its parent.

On CPU, XLA runs one executable on one thread even with several host devices, so processes
are how a run uses every core. Starting a worker (a fresh interpreter importing JAX) costs
seconds, so the pool lives for the life of the program; each worker is pinned to one core
and ends when its parent does.
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
import threading
import time
from concurrent.futures import ProcessPoolExecutor

import jax

WORKERS_DIED = (
    "pomcp-jax: the worker processes died before their episodes were done. Spawned workers "
    "re-import the main script: if it plans at import time, put the planning code under "
    "`if __name__ == \"__main__\":`, or pass workers=1")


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
        drop_pools()
        context = multiprocessing.get_context("spawn")
        cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
        pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_start_worker,
                                   initargs=(context.Value("i", 0), cores, os.getpid()))
        atexit.register(pool.shutdown, cancel_futures=True)
        _POOLS[workers] = pool
    return pool


_POOLS: dict[int, ProcessPoolExecutor] = {}  # the live pool, by size (see `worker_pool`)


def drop_pools() -> None:
    """Shuts the live pool down (without waiting for its workers) and forgets it."""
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
    it; where a loop runs kernel by kernel the hand-offs cost more than they gain (one
    search run that way: 80k simulations/s pinned vs 61k unpinned; docs/performance.md).
    Pinned, workers never compete for a core.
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
