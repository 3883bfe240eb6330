"""`pomcp-jax plot results/NAME.csv --out plots/NAME.png`: the paper's figure of a sweep."""

from __future__ import annotations

import argparse
import os

HELP = "draw a sweep's results as the paper's figure (mean ± std, or a 95 % CI with --ci)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("results", help="a results CSV written by `pomcp-jax sweep`")
    parser.add_argument("--out", help="the image (default plots/NAME.png)")
    parser.add_argument("--ci", action="store_true",
                        help="95 %% confidence intervals of the mean instead of ± std")
    parser.add_argument("--x", help="the x axis column (default: the sweep's [plot] x, else "
                        "the first varying of sims, size, length, fraction...)")
    parser.add_argument("--y", help="return (default), undiscounted, growth; for learn "
                        "sweeps a comma list of uncovered_pct, distance")
    parser.add_argument("--baseline", help="knowledge the growth is measured against "
                        "(default: the sweep's [plot] baseline, else legal)")
    parser.add_argument("--title", help="figure title (default: the sweep's figure)")
    parser.add_argument("--table", action="store_true",
                        help="also print the Markdown table (n, mean ± std, CI, paired diff; for "
                        "learn sweeps the metrics' mean ± std over seeds)")


def main(args: argparse.Namespace) -> int:
    from pomcp_jax import plot
    from pomcp_jax.commands._common import check_output

    if not os.path.exists(args.results):
        raise ValueError(f"results file not found: {args.results}")
    out = args.out or os.path.join(
        "plots", os.path.splitext(os.path.basename(args.results))[0] + ".png")
    check_output(out, "--out")
    plot.draw(args.results, out, ci=args.ci, x=args.x, y=args.y, baseline=args.baseline,
              title=args.title)
    print(out)
    if args.table:
        rows, meta = plot.load(args.results)
        x = args.x or plot.choose_x(rows, meta)
        if "knowledge" in rows[0]:
            print(plot.table(plot.on_axis(rows, meta, x), x, args.baseline or "legal"))
        else:  # a learn sweep
            print(plot.learn_table(rows, x))
    return 0
