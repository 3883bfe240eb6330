"""Figures of sweep results, and the (paired) statistics they show.

One results CSV is one paper figure. Points pool the per-episode returns of every row with
the same x and series (several seeds make one larger sample), so a point's n is the number
of episodes behind it. Error bars are mean ± std (the paper's convention) or a 95 % CI of the
mean (normal approximation, 1.96 standard errors). The growth figure (the paper's Fig. 4c)
uses paired differences: cells that differ only in knowledge share seeds and episode indices
(`evaluate` gives episode i the same instance whatever the planner), so
`growth = mean(r_i - b_i) / |mean(b_i)|` with error bars from the std of `r_i - b_i`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import textwrap

import numpy as np

from pomcp_jax.stats import ci95_half_width, mean_ci95, sample_std
from pomcp_jax.sweep import PRIOR_KEYS, ignored_prior_settings, parse_number, read_results

X_CANDIDATES = ("sims", "particles", "size", "length", "rocks", "fraction", "prior_value",
                "prior_count", "exploration", "half_efficiency")
LOG2_AXES = ("sims", "particles")
# x axes read from the recipe of each row's learned rule set (the sweep's meta "rules"): a
# data-efficiency study varies its training episodes through its rule sets, not a setting.
RECIPE_AXES = {"training_episodes": ("traces", "episodes")}
LOG10_AXES = ("training_episodes",)
# Settings that never split a series: they are the sample (seed) or follow from others.
NOT_SERIES = ("cell", "sweep", "seed", "rules", "rules_id", "fingerprint", "fixed", "traces",
              "first_episode")
# What an empty prior setting of a rule row means (a sweep leaves the defaults empty).
UNSET_SHOWN = {"prior_depth": "all", "prior_value": "c"}
PAIR_IGNORED = ("knowledge", "rules", "rules_id", *PRIOR_KEYS)
LABELS = {"sims": "simulations per step (= particles)", "particles": "particles",
          "size": "grid size N", "length": "path length L",
          "fraction": "fraction of the training examples used",
          "training_episodes": "training episodes (of the rules and of the network)",
          "discounted_return": "discounted return", "growth": "growth of discounted return (%)",
          "uncovered_pct": "non-covered examples (%)",
          "distance": "rule distance to full-data rules"}


@dataclasses.dataclass(frozen=True)
class Point:
    """One plotted point: `center` ± (`low`, `high`) from `n` samples."""

    x: float
    center: float
    low: float
    high: float
    n: int
    std: float


@dataclasses.dataclass(frozen=True)
class Series:
    label: str
    points: tuple[Point, ...]


LIST_COLUMNS = ("discounted_returns", "undiscounted_returns", "steps")


def load(path: str) -> tuple[list[dict], dict]:
    """The rows of a results CSV and its meta (NAME.meta.json, {} if absent).

    Every per-episode column is checked here, so that a damaged value is reported with the
    file, line and column; an incomplete last line (a run cut off mid-write) is left out
    with a warning on stderr.
    """
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a directory, not a results CSV")
    results = read_results(path)
    if results.repaired:
        print(f"pomcp-jax: warning: {path}: the last line is incomplete (a run cut off while "
              f"writing?) and is left out; {len(results.rows)} rows remain", file=sys.stderr)
    if not results.rows:
        raise ValueError(f"{path} has no finished cells to plot")
    for line, row in enumerate(results.rows, start=2):
        for column in LIST_COLUMNS:
            if column in row:
                _number_list(path, line, column, row[column])
    meta_path = os.path.splitext(path)[0] + ".meta.json"
    meta = {}
    if os.path.exists(meta_path):
        with open(meta_path) as f:
            try:
                meta = json.load(f)
            except json.JSONDecodeError as error:
                raise ValueError(f"{meta_path}: line {error.lineno} column {error.colno}: "
                                 f"not JSON ({error.msg})") from None
    return list(results.rows), meta


def _number_list(path: str, line: int, column: str, text: str) -> list:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: line {line}, column {column}: not a JSON list "
                         f"({error.msg} at character {error.colno}): {text[:40]!r}") from None
    if not isinstance(value, list) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise ValueError(f"{path}: line {line}, column {column}: expected a list of numbers, "
                         f"got {text[:40]!r}")
    return value


def x_values(path: str, rows: list[dict], x: str, log2: bool) -> None:
    """ValueError naming the line unless every row has a number for `x` (> 0 on a log axis)."""
    for line, row in enumerate(rows, start=2):
        try:
            value = parse_number(row[x])
        except ValueError:
            raise ValueError(f"{path}: line {line}, column {x}: {row[x]!r} is not a "
                             "number") from None
        if log2 and not value > 0:
            raise ValueError(f"{path}: line {line}, column {x}: {row[x]!r} cannot go on a "
                             "log2 axis (values must be > 0)")


def settings_of(rows: list[dict]) -> list[str]:
    """The setting columns: those between `sweep` and the first metric (see Sweep.columns)."""
    header = list(rows[0])
    first_metric = next(i for i, c in enumerate(header) if c in ("n", "examples"))
    return header[header.index("sweep") + 1:first_metric]


def varying(rows: list[dict]) -> list[str]:
    """Setting columns that take more than one value in `rows` (seeds etc. excluded)."""
    if not rows:
        return []
    return [k for k in settings_of(rows)
            if k not in NOT_SERIES and len({r[k] for r in rows if _applies(r, k)}) > 1]


def _applies(row: dict, setting: str) -> bool:
    """Whether `setting` means anything for `row` (see `sweep.ignored_prior_settings`)."""
    return setting not in ignored_prior_settings(row.get("knowledge", ""),
                                                 row.get("prior_form") or None)


def choose_x(rows: list[dict], meta: dict) -> str:
    x = (meta.get("plot") or {}).get("x")
    if x:
        return x
    moving = varying(rows)
    for candidate in X_CANDIDATES:
        if candidate in moving:
            return candidate
    raise ValueError("no setting varies across the rows: nothing to put on the x axis")


def on_axis(rows: list[dict], meta: dict, x: str) -> list[dict]:
    """`rows` as plotted against `x`: unchanged, unless x is one of RECIPE_AXES. Then each
    row of a learned rule set gets column x from that set's recipe in `meta`, and its
    knowledge becomes its kind ("rules:e10" -> "rules", as x now tells the sets apart); a
    row without one (legal knowledge) is repeated at every x, the flat line it is, so that
    it pairs with the rows at each."""
    if x not in RECIPE_AXES:
        return rows
    recipes = meta.get("rules") or {}

    def value(row: dict):
        item = recipes.get(row.get("rules") or "")
        for key in RECIPE_AXES[x]:
            item = item.get(key) if isinstance(item, dict) else None
        return item

    values = [value(r) for r in rows]
    placed = [dict(r, **{x: str(v), "knowledge": r["knowledge"].split(":")[0]})
              for r, v in zip(rows, values) if v is not None]
    if not placed:
        raise ValueError(f"no row's rule set has a learning recipe with "
                         f"{'.'.join(RECIPE_AXES[x])} for the x axis {x!r} (the recipes are "
                         "in NAME.meta.json beside the CSV, written by `pomcp-jax sweep`)")
    xs = sorted({r[x] for r in placed}, key=float)
    return placed + [dict(r, **{x: v}) for r, own in zip(rows, values) if own is None
                     for v in xs]


def _series_key(row: dict, x: str, splits: list[str]) -> str:
    parts = [row[k] if k == "knowledge" else f"{k}={row[k] or UNSET_SHOWN.get(k, '')}"
             for k in splits if k != x and _applies(row, k)]
    return ", ".join(parts) or "all"


def _summarise(x: float, samples: np.ndarray, ci: bool, scale: float = 1.0) -> Point:
    n = samples.shape[0]
    mean = float(samples.mean()) * scale
    std = sample_std(samples) * abs(scale)
    half = ci95_half_width(std, n) if ci else std
    return Point(x=x, center=mean, low=mean - half, high=mean + half, n=n, std=std)


def _returns(row: dict, column: str = "discounted_returns") -> np.ndarray:
    return np.asarray(json.loads(row[column]), dtype=float)


def return_series(rows: list[dict], x: str, ci: bool = False,
                  metric: str = "discounted_returns") -> list[Series]:
    """Mean return per (series, x), pooling the episodes of all rows (seeds) of a point."""
    splits = [k for k in varying(rows) if k != x]
    groups: dict[str, dict[float, list[np.ndarray]]] = {}
    for row in rows:
        key = _series_key(row, x, splits)
        groups.setdefault(key, {}).setdefault(parse_number(row[x]), []).append(
            _returns(row, metric))
    return [Series(label, tuple(_summarise(xv, np.concatenate(parts), ci)
                                for xv, parts in sorted(points.items())))
            for label, points in sorted(groups.items(), key=lambda kv: _order(kv[0]))]


def _order(label: str) -> tuple:
    """Baselines first: pure, legal, preferred, then rule sets."""
    for rank, name in enumerate(("pure", "legal", "preferred")):
        if label.startswith(name):
            return (rank, label)
    return (9, label)


def _pair_key(row: dict, x: str, splits: list[str]) -> tuple:
    """What must match for two rows to be paired: everything but the knowledge and the
    settings of its prior (a legal row pairs with the rule rows of every prior form)."""
    return tuple(row[k] for k in [x, "seed", "first_episode", "episodes", *splits]
                 if k in row and k not in PAIR_IGNORED)


def paired_differences(rows: list[dict], x: str, baseline: str,
                       metric: str = "discounted_returns") -> dict:
    """{(label, x): (diffs[n], baseline returns[n])} pairing each row with the baseline row
    that differs from it only in knowledge (same seed and episodes: same instances)."""
    splits = [k for k in varying(rows) if k != x]
    base = {_pair_key(r, x, splits): r for r in rows if r["knowledge"] == baseline}
    if not base:
        have = sorted({r["knowledge"] for r in rows})
        raise ValueError(f"no rows with baseline knowledge {baseline!r} (have: "
                         f"{', '.join(have)})")
    out: dict[tuple[str, float], list[tuple[np.ndarray, np.ndarray]]] = {}
    label_splits = [k for k in varying(rows) if k != x]
    for row in rows:
        if row["knowledge"] == baseline:
            continue
        partner = base.get(_pair_key(row, x, splits))
        if partner is None:
            continue
        b, r = _returns(partner, metric), _returns(row, metric)
        key = (_series_key(row, x, label_splits), parse_number(row[x]))
        out.setdefault(key, []).append((r - b, b))
    return {k: (np.concatenate([d for d, _ in v]), np.concatenate([b for _, b in v]))
            for k, v in out.items()}


def growth_series(rows: list[dict], x: str, baseline: str, ci: bool = False) -> list[Series]:
    """The paper's growth rate (%): paired mean difference over |baseline mean|."""
    groups: dict[str, list[Point]] = {}
    for (label, xv), (diffs, base) in paired_differences(rows, x, baseline).items():
        scale = 100.0 / max(abs(float(base.mean())), 1e-9)
        groups.setdefault(label, []).append(_summarise(xv, diffs, ci, scale))
    return [Series(label, tuple(sorted(points, key=lambda p: p.x)))
            for label, points in sorted(groups.items())]


def learn_series(rows: list[dict], x: str, metric: str, ci: bool = False) -> list[Series]:
    """A learn sweep's metric (non-covered %, distance) per x, over seeds."""
    splits = [k for k in varying(rows) if k not in (x, "seed")]
    groups: dict[str, dict[float, list[float]]] = {}
    for row in rows:
        value = parse_number(row[metric])
        if math.isnan(value):
            continue
        groups.setdefault(_series_key(row, x, splits), {}).setdefault(
            parse_number(row[x]), []).append(value)
    return [Series(label, tuple(_summarise(xv, np.asarray(v), ci)
                                for xv, v in sorted(points.items())))
            for label, points in sorted(groups.items())]


def table(rows: list[dict], x: str, baseline: str | None = "legal") -> str:
    """A Markdown table: per point n, mean ± std, 95 % CI and the paired difference to the
    baseline (mean and 95 % CI), the numbers docs/results.md quotes."""
    pairs = ({} if baseline is None or not any(r["knowledge"] == baseline for r in rows)
             else paired_differences(rows, x, baseline))
    at_limit = _at_step_limit(rows, x)
    lines = [(f"| {x} | knowledge | n | mean ± std | 95 % CI | paired diff vs {baseline} "
             "(95 % CI) | at step limit |"), "|---|---|---|---|---|---|---|"]
    for series in return_series(rows, x):
        for p in series.points:
            half = ci95_half_width(p.std, p.n)
            diff = ""
            if (series.label, p.x) in pairs:
                mean, low, high = mean_ci95(pairs[(series.label, p.x)][0])
                diff = f"{mean:+.2f} ({low:+.2f}, {high:+.2f})"
            lines.append(f"| {_fmt_x(p.x)} | {series.label} | {p.n} | {p.center:.2f} ± "
                         f"{p.std:.2f} | ({p.center - half:.2f}, {p.center + half:.2f}) | "
                         f"{diff} | {at_limit.get((series.label, p.x), '')} |")
    return "\n".join(lines)


def learn_table(rows: list[dict], x: str, metrics: tuple[str, ...] = ("uncovered_pct",
                                                                      "distance")) -> str:
    """A learn sweep's Markdown table: per series and x, the seeds and each metric's
    mean ± std (blank where a metric has no value)."""
    points = {m: {(s.label, p.x): p for s in learn_series(rows, x, m) for p in s.points}
              for m in metrics}
    keys = sorted({k for by_key in points.values() for k in by_key})
    lines = [f"| {x} | series | n | " + " | ".join(f"{LABELS.get(m, m)} (mean ± std)"
                                                    for m in metrics) + " |",
             "|---|---|---|" + "---|" * len(metrics)]
    for label, xv in keys:
        found = [points[m].get((label, xv)) for m in metrics]
        n = max(p.n for p in found if p is not None)
        cells = " | ".join("" if p is None else f"{p.center:.2f} ± {p.std:.2f}" for p in found)
        lines.append(f"| {_fmt_x(xv)} | {label} | {n} | {cells} |")
    return "\n".join(lines)


def _at_step_limit(rows: list[dict], x: str) -> dict[tuple[str, float], int]:
    """{(series, x): episodes that ran to the simulation horizon, the real step limit}."""
    splits = [k for k in varying(rows) if k != x]
    out: dict[tuple[str, float], int] = {}
    for row in rows:
        if not row.get("steps") or not row.get("resolved"):
            continue
        limit = json.loads(row["resolved"]).get("max_depth")
        key = (_series_key(row, x, splits), parse_number(row[x]))
        out[key] = out.get(key, 0) + int((_returns(row, "steps") >= limit).sum())
    return out


def _fmt_x(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


def draw(path: str, out: str, *, ci: bool = False, x: str | None = None,
         y: str | None = None, baseline: str | None = None, title: str | None = None) -> str:
    """Draws the figure of the results at `path` into `out` (PNG, PDF, SVG by extension).

    y: "return" (default for evaluate sweeps), "undiscounted", "growth" (needs a baseline,
    default "legal"), or for learn sweeps "uncovered_pct,distance" (the default: two panels).
    """
    try:
        import matplotlib
    except ImportError:
        raise ValueError("plotting needs matplotlib: pip install 'pomcp-jax[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, meta = load(path)
    spec = meta.get("plot") or {}
    x = x or choose_x(rows, meta)
    rows = on_axis(rows, meta, x)
    if x not in rows[0]:
        raise ValueError(f"{path} has no column {x!r} for the x axis")
    x_values(path, rows, x, x in LOG2_AXES or bool(spec.get("log2")))
    kind = meta.get("kind") or ("learn" if "uncovered_pct" in rows[0] else "evaluate")
    y = y or spec.get("y") or ("uncovered_pct,distance" if kind == "learn" else "return")
    panels = [p.strip() for p in y.split(",")] if kind == "learn" else [y]
    fig, axes = plt.subplots(1, len(panels), figsize=(6.4 * len(panels), 4.4), squeeze=False)
    band = "95 % CI" if ci else "mean ± std"
    for ax, panel in zip(axes[0], panels):
        if kind == "learn":
            if panel not in rows[0]:
                raise ValueError(f"{path} has no column {panel!r}")
            series, ylabel = learn_series(rows, x, panel, ci), LABELS.get(panel, panel)
        elif panel == "growth":
            base = baseline or spec.get("baseline") or "legal"
            series = growth_series(rows, x, base, ci)
            ylabel = f"{LABELS['growth']} vs {base}"
            ax.axhline(0.0, color="grey", lw=0.8)
        elif panel in ("return", "undiscounted"):
            metric = "discounted_returns" if panel == "return" else "undiscounted_returns"
            series = return_series(rows, x, ci, metric)
            ylabel = "discounted return" if panel == "return" else "undiscounted return"
        else:
            raise ValueError(f"unknown y {panel!r}; choose return, undiscounted or growth")
        for s in series:
            xs = np.array([p.x for p in s.points])
            c = np.array([p.center for p in s.points])
            lo, hi = np.array([p.low for p in s.points]), np.array([p.high for p in s.points])
            line, = ax.plot(xs, c, marker="o", label=s.label)
            ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.18)
        ticks = sorted({p.x for s in series for p in s.points})
        if x in LOG2_AXES or spec.get("log2"):
            ax.set_xscale("log", base=2)
            ax.set_xticks(ticks, [f"$2^{{{round(math.log2(t))}}}$" for t in ticks])
        elif x in LOG10_AXES:
            ax.set_xscale("log")
            ax.set_xticks(ticks, [_fmt_x(t) for t in ticks])
        elif all(float(t).is_integer() for t in ticks):
            ax.set_xticks(ticks)  # grid sizes, path lengths
        ax.set_xlabel(spec.get("xlabel") or LABELS.get(x, x))
        ax.set_ylabel(f"{spec.get('ylabel') or ylabel} ({band})")
        ax.grid(True, alpha=0.3)
        if kind != "learn" or len(series) > 1:
            ax.legend(title="knowledge" if kind != "learn" else None, fontsize="small")
    ns = sorted({p.n for ax_series in [series] for s in ax_series for p in s.points})
    n_text = f"n = {ns[0]}" if len(ns) == 1 else f"n = {ns[0]}..{ns[-1]}"
    heading = title or spec.get("title") or meta.get("figure") or meta.get("name", "")
    width = 75 * len(panels)  # characters that fit the figure's width, so nothing is cut off
    fig.suptitle(textwrap.fill(f"{heading}  ({n_text} per point)", width), fontsize="medium")
    fig.tight_layout()
    directory = os.path.dirname(out)
    if directory:
        os.makedirs(directory, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
