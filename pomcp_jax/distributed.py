"""Runs over several processes, on one host or many, with JAX's own multi-process runtime.

Episodes are independent, so a multi-process run needs no global computation: each process
plays a contiguous slice of the episodes with its own devices and worker pool, and
`evaluate` gathers the per-episode results in episode order with
`multihost_utils.process_allgather` (over gloo on CPU). Episode i depends on the seed and i
only (`episode.episode_key`), so every process ends with exactly the results one process
would have computed, episode for episode.

On one host, `pomcp-jax run --processes N` starts the processes itself; on several, each
host starts one with the same `--coordinator HOST:PORT --num-processes N` and
its own `--process-id` (docs/performance.md has the commands). Only process 0 prints and
writes files.
"""

from __future__ import annotations

import jax
import numpy as np

from pomcp_jax.episode import EpisodeResult

__all__ = ["gather", "gather_max", "initialize", "is_leader", "process_slice"]


def initialize(coordinator: str, num_processes: int, process_id: int) -> None:
    """Joins this process to a run of `num_processes` coordinated at `coordinator`
    ("host:port", served by process 0). Call before anything else touches JAX's backend."""
    if num_processes < 1 or not 0 <= process_id < num_processes:
        raise ValueError(f"--process-id must be in 0..{num_processes - 1} for "
                         f"--num-processes {num_processes}, got {process_id}")
    host, _, port = coordinator.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"--coordinator {coordinator!r}: expected HOST:PORT")
    # CPU processes exchange the gathered results over gloo (XLA:CPU's default has none)
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(coordinator_address=coordinator, num_processes=num_processes,
                               process_id=process_id)


def is_leader() -> bool:
    """Whether this process prints and writes: process 0, or the only one."""
    return jax.process_index() == 0


def process_slice(episodes: int, index: int | None = None, count: int | None = None
                  ) -> tuple[int, int]:
    """(first, size): the contiguous share of episodes 0..episodes-1 that process `index`
    of `count` plays (default: this one). Shares differ by at most one episode."""
    index = jax.process_index() if index is None else index
    count = jax.process_count() if count is None else count
    base, extra = divmod(episodes, count)
    first = index * base + min(index, extra)
    return first, base + (index < extra)


def gather(results: EpisodeResult, episodes: int) -> EpisodeResult:
    """Every process's slice (`process_slice`) of `episodes`, concatenated in episode order
    on every process. A collective: every process must call it."""
    from jax.experimental import multihost_utils

    count = jax.process_count()
    sizes = [process_slice(episodes, i, count)[1] for i in range(count)]
    widest = max(sizes)

    def one(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x)
        padded = np.zeros((widest, *x.shape[1:]), x.dtype)
        padded[:x.shape[0]] = x
        stacked = np.asarray(multihost_utils.process_allgather(padded))  # [count, widest, ...]
        return np.concatenate([stacked[i, :n] for i, n in enumerate(sizes)])

    return jax.tree_util.tree_map(one, results)


def gather_max(value: float) -> float:
    """The largest of every process's `value` (a collective)."""
    from jax.experimental import multihost_utils

    return float(np.max(multihost_utils.process_allgather(np.float64(value))))
