"""Planner throughput on RockSample paper-12x4 with legal knowledge (a figure, not a test).

Prints, per simulation count: compile seconds, simulations/s of one search (one real step of
one episode), of 64 searches mapped one at a time (lanes=1, the CPU default) and vmapped
together (lanes=64), the tree's bytes, and the particle-update time at the same number of
particles; then the time of one rollout from the root, the bulk of a simulation.
Run: `python benchmarks/throughput.py [--sims 10 12 15] [--repeats 3]`.
Use `pomcp-jax run --workers 2` for the multi-process figure (a whole-run measurement).
"""

from __future__ import annotations

import argparse
import functools

import jax
import jax.numpy as jnp
from _timing import (
    batched_search_fn,
    compile_and_best,
    first_step,
    paper_12x4,
    peak_rss_mib,
    pin_to_one_core,
    root_search_fn,
)

from pomcp_jax import belief, rng
from pomcp_jax.config import PlannerConfig
from pomcp_jax.search import rollout


def particle_update_fn(domain, num: int):
    key = rng.key(0)
    instance = domain.sample_instance(key)
    state = domain.sample_state(key, instance)
    particles = domain.initial_belief(key, instance, num)
    summary = domain.initial_summary(instance)
    action, obs = jnp.int32(5), jnp.int32(1)  # check rock 0, read "good"
    return jax.jit(functools.partial(belief.update, domain=domain, instance=instance,
                                     particles=particles, action=action, obs=obs,
                                     summary=summary, real_state=state))


def rollouts_fn(domain, count: int):
    """`count` legal rollouts from the first real state, one after another (depth 0)."""
    config = PlannerConfig(num_simulations=1).validate(domain)
    instance, state = first_step(domain)

    def total(k):
        def one(i, acc):
            return acc + rollout(rng.fold_in(k, i), domain, config, instance, state, None,
                                 jnp.int32(0), jnp.bool_(False))
        return jax.lax.fori_loop(0, count, one, jnp.float32(0))

    return jax.jit(total), config.max_depth


def tree_bytes(domain, sims: int) -> int:
    a, o = domain.num_actions, domain.num_observations
    return (sims + 1) * (a * 4 * 2 + a * o * 4 + a + 4)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sims", type=int, nargs="+", default=[10, 12, 15],
                        help="log2 of the simulation counts (10 12 15)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--unpinned", action="store_true",
                        help="use every core (default: pinned to one, as the workers are)")
    parser.add_argument("--batch-up-to", type=int, default=12,
                        help="largest log2 sims for the 64-search batches (12; 15 takes long)")
    args = parser.parse_args()
    cores = pin_to_one_core(not args.unpinned)
    domain = paper_12x4()
    print(f"backend {jax.default_backend()}, devices {len(jax.devices())}, {cores}, "
          f"domain paper-12x4, legal knowledge, best of {args.repeats}")
    print(f"{'sims':>6} {'compile s':>9} {'1 search sims/s':>16} {'64 lanes=1':>11} "
          f"{'64 lanes=64':>12} {'tree MiB':>9} {'update ms':>10} {'peak RSS MiB':>12}")
    for log2 in args.sims:
        sims = 2 ** log2
        config = PlannerConfig(num_simulations=sims)
        compile_s, one = compile_and_best(root_search_fn(domain, config), rng.key(1),
                                          repeats=args.repeats)
        rates = []
        for lanes in (1, 64):
            if log2 > args.batch_up_to:
                rates.append(float("nan"))
                continue
            _, t = compile_and_best(batched_search_fn(domain, config, lanes), repeats=1)
            rates.append(64 * sims / t)
        _, update = compile_and_best(particle_update_fn(domain, sims), rng.key(2),
                                     repeats=max(args.repeats, 5))
        print(f"{sims:>6} {compile_s:>9.2f} {sims / one:>16,.0f} {rates[0]:>11,.0f} "
              f"{rates[1]:>12,.0f} {tree_bytes(domain, sims) / 2**20:>9.2f} "
              f"{update * 1e3:>10.2f} {peak_rss_mib():>12.0f}")
    count = 20_000
    fn, horizon = rollouts_fn(domain, count)
    _, t = compile_and_best(fn, rng.key(3), repeats=args.repeats)
    # from the start, a random legal walk almost never exits east within the horizon
    print(f"one rollout from the root: {t / count * 1e6:.2f} us, "
          f"{t / count / horizon * 1e9:.1f} ns per step of its {horizon}-step horizon")


if __name__ == "__main__":
    main()
