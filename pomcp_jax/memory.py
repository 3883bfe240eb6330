"""A lower bound on the memory a planner configuration needs, checked before anything compiles.

XLA allocates a configuration's arrays only when the compiled program first runs; a grid or
a tree too big for the machine then ends in an allocation failure deep inside JAX, after the
compile. The largest arrays are known from the static configuration alone: the search tree
(`[N, A]` statistics and `[N, A, O]` children, N = simulations + 1, per episode of a batch),
the per-node belief summaries when knowledge needs them, and, for random RockSample
instances, the draw over all N x N cells. `check_fits` adds them up and refuses a
configuration whose lower bound exceeds the memory of the device it would run on.
"""

from __future__ import annotations

import os

GB = 1024**3


def estimate(domain, config, batch: int = 1) -> list[tuple[str, int]]:
    """`(what, bytes)` of the largest arrays of one jitted call (a lower bound)."""
    nodes = config.num_simulations + 1
    a, o = domain.num_actions, domain.num_observations
    per_episode = nodes * a * (4 + 4 + 1) + nodes * a * o * 4 + nodes * 4
    if config.sim_batch > 1:
        per_episode += nodes * a * 4  # the virtual loss of the pending descents
    if config.needs_node_summaries:
        per_episode += nodes * 4 * max(a, 8)  # a summary of a few floats per entity
    particles = config.num_particles or config.num_simulations
    tree = f"search tree ({nodes:,} nodes x {a} actions x {o} observations, {batch} episode(s))"
    out = [(tree, per_episode * batch), (f"particles ({particles:,})", particles * 16 * batch)]
    size = getattr(domain, "size", None)
    if isinstance(size, int) and getattr(domain, "layout", "x") is None:
        # a uniform draw and an argsort over every cell of the grid (rocksample)
        out.append((f"random instance over the {size:,} x {size:,} grid", 8 * size * size))
    return out


def available() -> tuple[int, str]:
    """Bytes of memory of the default JAX device (physical memory on CPU) and its name."""
    import jax

    device = jax.devices()[0]
    if device.platform != "cpu":
        stats = device.memory_stats() or {}
        if stats.get("bytes_limit"):
            return int(stats["bytes_limit"]), f"{device.device_kind} memory"
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"), "this machine's memory"


def check_fits(domain, config, batch: int | None = None) -> None:
    """ValueError (one line, with the figures) when the lower bound cannot fit."""
    parts = estimate(domain, config, batch or 1)
    need = sum(b for _, b in parts)
    have, where = available()
    if need > have:
        what, biggest = max(parts, key=lambda p: p[1])
        raise ValueError(f"this configuration needs at least {need / GB:,.1f} GB ({what}: "
                         f"{biggest / GB:,.1f} GB), more than {where} ({have / GB:,.1f} GB); "
                         "use a smaller grid, fewer simulations or a smaller --batch")
