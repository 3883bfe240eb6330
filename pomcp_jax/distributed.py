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
writes results. A sweep's decisions (which cells to run, whether a trace or rule file is
made already) are process 0's, and so are its files: `share` and `share_file` send them to
every process before the collective evaluation that depends on them.
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING

import jax
import numpy as np

if TYPE_CHECKING:
    from pomcp_jax.episode import EpisodeResult

__all__ = ["gather", "gather_max", "initialize", "is_leader", "process_slice", "share",
           "share_bytes", "share_file"]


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


def gather_max(*values: float) -> tuple[float, ...]:
    """For each of `values`, the largest over every process (one collective)."""
    from jax.experimental import multihost_utils

    stacked = np.asarray(multihost_utils.process_allgather(np.asarray(values, np.float64)))
    return tuple(float(x) for x in stacked.max(axis=0))


def share_bytes(data: bytes | None) -> bytes | None:
    """Process 0's `data` (bytes or None) on every process; `data` itself in a one-process
    run. A collective: every process must call it (the others' `data` is ignored)."""
    if jax.process_count() == 1:
        return data
    from jax.experimental.multihost_utils import broadcast_one_to_all

    mine = data if is_leader() else None
    size = int(broadcast_one_to_all(np.int64(-1 if mine is None else len(mine))))
    if size < 0:
        return None
    buffer = np.frombuffer(mine, np.uint8) if mine is not None else np.zeros(size, np.uint8)
    return bytes(np.asarray(broadcast_one_to_all(buffer)))


def share(value):
    """Process 0's `value` (anything JSON can write) on every process (a collective)."""
    if jax.process_count() == 1:
        return value
    return json.loads(share_bytes(json.dumps(value).encode() if is_leader() else None))


def share_file(path: str | None, local: str) -> str | None:
    """Process 0's file at `path` (None: it has none) on every process: the others write its
    bytes to `local` and get that path; None on every process if process 0 has no file. A
    collective: every process must call it, so that all take the same branch after it."""
    if jax.process_count() == 1:
        return path
    data = None
    if is_leader() and path is not None:
        with open(path, "rb") as f:
            data = f.read()
    data = share_bytes(data)
    if data is None or is_leader():
        return path if data is not None else None
    os.makedirs(os.path.dirname(local) or ".", exist_ok=True)
    temporary = f"{local}.tmp{os.getpid()}"
    with open(temporary, "wb") as f:
        f.write(data)
    os.replace(temporary, local)
    return local
