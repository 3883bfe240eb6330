"""`pomcp-jax sweep CONFIG --out results/NAME.csv`: run a grid of cells, resumably."""

from __future__ import annotations

import argparse
import os
import sys
from typing import TYPE_CHECKING

from pomcp_jax.commands._common import add_process_arguments

if TYPE_CHECKING:  # the sweep package is imported when a command runs, not at start-up
    from pomcp_jax.sweep import Sweep

HELP = ("run a sweep config or a study of several (experiments/*.toml); finished cells are "
        "kept, a rerun resumes")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("config", help="the sweep config (TOML), e.g. experiments/"
                        "rocksample_particles.toml, or a study naming several "
                        "(experiments/prior_forms.toml)")
    parser.add_argument("--out", help="results CSV (default results/NAME.csv, "
                        "results/NAME_quick.csv with --quick); for a study, the folder of "
                        "its parts' CSVs (default results/)")
    parser.add_argument("--quick", action="store_true",
                        help="the config's small [quick] preset (minutes on 2 cores)")
    parser.add_argument("--workers", type=int,
                        help="processes per cell (default: one per core on CPU)")
    parser.add_argument("--only", action="append", default=[], metavar="SETTING=V1,V2",
                        help="run only the cells with these values (repeatable), e.g. "
                             "--only knowledge=legal,rules:paper; the ids are the grid's, "
                             "so a later full run skips them")
    parser.add_argument("--list", action="store_true",
                        help="print the cells (id, done?, settings) and exit")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-verify", action="store_true",
                        help="plan without first checking each rule file against clingo")
    add_process_arguments(parser)


def default_out(sweep_name: str, quick: bool, folder: str = "results") -> str:
    return os.path.join(folder, sweep_name + ("_quick" if quick else "") + ".csv")


def main(args: argparse.Namespace) -> int:
    from pomcp_jax import sweep as sweeps
    from pomcp_jax.sweep import study

    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    configs = study.parts(args.config)
    if configs is None:
        return run_one(sweeps.load(args.config, quick=args.quick), args.out, args)
    folder = args.out or "results"
    if os.path.isfile(folder):
        raise ValueError(f"--out: {folder} is a file; a study writes one CSV per part into "
                         "a folder")
    # Every part is loaded before any runs: an hour of the first must not end on a typo in
    # the second.
    for sweep in [sweeps.load(config, quick=args.quick) for config in configs]:
        run_one(sweep, None, args, folder)
    return 0


def run_one(sweep: Sweep, out: str | None, args: argparse.Namespace, folder: str = "results") -> int:
    """Runs (or with --list, lists) one loaded sweep into `out` (default FOLDER/NAME.csv)."""
    from pomcp_jax import sweep as sweeps
    from pomcp_jax.commands._common import check_output

    out = out or default_out(sweep.name, args.quick, folder)
    check_output(out, "--out")
    only = sweeps.parse_only(args.only)
    if args.list:
        print(f"{sweep.name} -> {out}", file=sys.stderr)
        done = sweeps.read_results(out).cells
        for cell in sweeps.select(sweep, only):
            print(f"{cell.id}  {'done' if cell.id in done else 'todo'}  {cell.label()}")
        return 0
    from pomcp_jax.distributed import is_leader
    from pomcp_jax.evaluate import default_workers

    workers = args.workers or default_workers()

    def log(text: str) -> None:  # process 0's, in a multi-process run
        if is_leader():
            print(text, file=sys.stderr)

    log(f"sweep {sweep.name} ({sweep.kind}, {len(sweep.cells())} cells) -> {out}")
    report = sweeps.run(sweep, out, workers=workers, progress=not args.no_progress,
                        log=log, only=only, verify=not args.no_verify)
    print(f"{out}: {report.ran} cells run, {report.skipped} already there, "
          f"{report.total} in all ({report.seconds:.1f} s)")
    return 0
