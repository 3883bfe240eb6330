"""Simulations batched within one tree (`--sim-batch K`): speed and returns vs K (a figure).

Prints, on RockSample paper-12x4 with legal knowledge and on whatever backend JAX sees:
simulations/s of one root search at 2^--sims for every K, side by side in one run, then the
returns of --episodes paired episodes at 2^--play-sims for every K, each with its paired
difference from K = 1 (the cost in quality of the virtual loss and the stale statistics).
Run: `python benchmarks/sim_batch.py [--batches 1 2 4 8 16] [--sims 12] [--play-sims 10]
[--episodes 20]`.
"""

from __future__ import annotations

import argparse

import jax
import numpy as np
from _timing import compile_and_best, paper_12x4, pin_to_one_core, root_search_fn

from pomcp_jax import rng
from pomcp_jax.config import PlannerConfig
from pomcp_jax.evaluate import evaluate
from pomcp_jax.plot import ci95_half_width


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 2, 4, 8, 16],
                        help="the K to compare (1 2 4 8 16); the first is the baseline")
    parser.add_argument("--sims", type=int, default=12,
                        help="log2 simulations of the timed root search (12)")
    parser.add_argument("--play-sims", type=int, default=10,
                        help="log2 simulations per step of the paired episodes (10)")
    parser.add_argument("--episodes", type=int, default=20,
                        help="paired episodes per K (20; 0 skips the returns)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--unpinned", action="store_true",
                        help="use every core (default: pinned to one, as the workers are)")
    args = parser.parse_args()
    cores = pin_to_one_core(not args.unpinned)
    domain = paper_12x4()
    sims = 2 ** args.sims
    print(f"backend {jax.default_backend()}, {cores}, paper-12x4, legal knowledge")
    print(f"one root search at {sims} simulations, best of {args.repeats}")
    print(f"{'K':>4} {'compile s':>9} {'sims/s':>10} {'vs first':>9}")
    base = None
    for batch in args.batches:
        config = PlannerConfig(num_simulations=sims, sim_batch=batch)
        compile_s, best = compile_and_best(root_search_fn(domain, config), rng.key(1),
                                           repeats=args.repeats)
        rate = sims / best
        base = base or rate
        print(f"{batch:>4} {compile_s:>9.2f} {rate:>10,.0f} {rate / base:>8.2f}x")
    if args.episodes < 1:
        return
    play = 2 ** args.play_sims
    print(f"{args.episodes} paired episodes (seed {args.seed}) at {play} simulations per step")
    print(f"{'K':>4} {'discounted return':>22} {'paired diff vs first (95% CI)':>34} "
          f"{'sims/s':>10}")
    first = None
    for batch in args.batches:
        run = evaluate(domain, PlannerConfig(num_simulations=play, sim_batch=batch),
                       seed=args.seed, episodes=args.episodes, workers=1, progress=False)
        s = run.summary()
        returns = np.asarray(run.results.discounted_return, float)
        first = returns if first is None else first
        diff = returns - first
        half = ci95_half_width(diff.std(ddof=1), len(diff)) if len(diff) > 1 else 0.0
        print(f"{batch:>4} {s['discounted_return_mean']:>10.2f} ± "
              f"{s['discounted_return_stderr']:.2f} (se) {diff.mean():>+12.2f} "
              f"({diff.mean() - half:+.2f} .. {diff.mean() + half:+.2f}) "
              f"{s['sims_per_s']:>10,.0f}")


if __name__ == "__main__":
    main()
