"""Simulations/s of vmapped lanes on whatever backend JAX sees (a figure, not a test).

Each row runs `lanes` root searches of RockSample paper-12x4 with legal knowledge (one
instance each) as one vmapped call, and prints the compile seconds, the run seconds, the
simulations/s of all lanes together and per lane, and the memory per lane: XLA's own count
for the compiled call (arguments, outputs and temporaries, `memory_analysis`) divided by
the lanes, beside `pomcp_jax.memory`'s lower bound for one search. Lanes double from 1 to
--max-lanes (default 4096 on an accelerator, 64 on CPU, where vmapped lanes are slow:
docs/results.md, section 5).
Run: `python benchmarks/device.py [--sims 12] [--max-lanes N] [--sim-batch K]`.
"""

from __future__ import annotations

import argparse

import jax
from _timing import batched_search_fn, best_run, compile_timed, paper_12x4, pin_to_one_core

from pomcp_jax import memory
from pomcp_jax.config import PlannerConfig

MIB = 2**20


def compiled_bytes(compiled) -> float:
    """Bytes XLA reserves for one compiled call (nan where the backend does not say)."""
    stats = compiled.memory_analysis()
    if stats is None:
        return float("nan")
    return float(stats.argument_size_in_bytes + stats.output_size_in_bytes
                 + stats.temp_size_in_bytes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sims", type=int, default=12, help="log2 simulations (12)")
    parser.add_argument("--max-lanes", type=int,
                        help="the largest lane count (4096 on accelerators, 64 on CPU)")
    parser.add_argument("--sim-batch", type=int, default=1,
                        help="simulations batched within each tree (1)")
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    backend = jax.default_backend()
    # on CPU, one core per process as the workers run; an accelerator's host thread needs none
    cores = pin_to_one_core(backend == "cpu")
    top = args.max_lanes or (64 if backend == "cpu" else 4096)
    domain = paper_12x4()
    sims = 2 ** args.sims
    config = PlannerConfig(num_simulations=sims, sim_batch=args.sim_batch)
    bound = sum(b for _, b in memory.estimate(domain, config.validate(domain)))
    device = jax.devices()[0]
    print(f"backend {backend} ({device.device_kind}), {cores}, paper-12x4, legal knowledge, "
          f"{sims} simulations, sim batch {args.sim_batch}, best of {args.repeats}")
    print(f"{'lanes':>6} {'compile s':>9} {'run s':>8} {'sims/s':>12} {'per lane':>10} "
          f"{'MiB/lane':>9} {'bound MiB':>9}")
    lanes = 1
    while lanes <= top:
        fn = batched_search_fn(domain, config, lanes, batch=lanes)
        compiled, compile_s = compile_timed(fn)
        best = best_run(compiled, repeats=args.repeats)
        per_lane = compiled_bytes(compiled) / lanes
        rate = lanes * sims / best
        print(f"{lanes:>6} {compile_s:>9.2f} {best:>8.3f} {rate:>12,.0f} {rate / lanes:>10,.0f} "
              f"{per_lane / MIB:>9.2f} {bound / MIB:>9.2f}", flush=True)
        lanes *= 2


if __name__ == "__main__":
    main()
