"""`pomcp-jax trace`: play episodes like `run` and save every step for the learner.

The file format is described in `pomcp_jax.traces`. With `--append` the new episodes go after
those already in the file (same domain and signature, else an error); the write is atomic.
"""

from __future__ import annotations

import argparse

from pomcp_jax.commands._common import (
    add_domain_arguments,
    add_planner_arguments,
    add_run_arguments,
    check_output,
    config_from_args,
    domain_from_args,
)

HELP = "play POMCP episodes and save root features, actions and rewards as a trace file"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_domain_arguments(parser)
    add_planner_arguments(parser)
    add_run_arguments(parser)
    parser.add_argument("--out", required=True, help="the trace file (.npz) to write")
    parser.add_argument("--append", action="store_true",
                        help="add the episodes to an existing trace file")


def main(args: argparse.Namespace) -> int:
    from pomcp_jax.evaluate import default_workers
    from pomcp_jax.traces import record

    domain = domain_from_args(args)
    check_output(args.out, "--out")
    config = config_from_args(args, domain, record_features=True)
    recording = record(domain, config, args.out, seed=args.seed, episodes=args.episodes,
                       batch=args.batch, workers=args.workers or default_workers(),
                       lanes=args.lanes,
                       progress=not args.no_progress, append=args.append)
    traces, s = recording.traces, recording.evaluation.summary()
    print(f"{args.out}: {traces.num_episodes} episodes, {traces.num_steps} steps "
          f"({len(traces.meta['runs'])} run(s)); this run: {s['episodes']} episodes, "
          f"discounted return {s['discounted_return_mean']:.3f} ± "
          f"{s['discounted_return_std']:.3f}, {recording.wall_s:.1f} s")
    return 0
