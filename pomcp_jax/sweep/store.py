"""The results file of a sweep: one CSV row per finished cell, safe against kills.

Every finished cell is appended at once, as one `write` of one line, then flushed and
fsync'ed, so a kill loses at most the cell that was running; a partially written last line
(the only damage a kill can do) is detected and cut off on restart (`read_results`). A file
holds the rows of one configuration only: `check_compatible` refuses, with one line naming
what differs, a config change that would mix rows measured under other settings into it
(other episodes, rollout policy, rules file...). Growing the grid (a new particle count, a
new seed) is not a change of that kind. Rows whose rules were learned by an older learner
(`pomcp_jax.learn.version`) are moved to `NAME.superseded.csv` when a sweep resumes
(`set_aside_superseded`): their cells run again, the other rows stay.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import math
import os
from collections.abc import Iterator
from typing import Any

from pomcp_jax.learn import version
from pomcp_jax.sweep.identity import canonical
from pomcp_jax.sweep.schema import Sweep, learner_version


@dataclasses.dataclass(frozen=True)
class Results:
    """The rows of a results CSV, as strings keyed by column (`cell` ids unique)."""

    header: tuple[str, ...]
    rows: tuple[dict, ...]
    repaired: bool = False

    @property
    def cells(self) -> set[str]:
        return {r["cell"] for r in self.rows}


def read_results(path: str, repair: bool = False) -> Results:
    """Reads a results CSV; a partially written last line is dropped (and cut from the file
    if `repair`). A damaged line anywhere else, or a repeated cell, is an error."""
    if not os.path.exists(path):
        return Results(header=(), rows=())
    with open(path, "rb") as f:
        data = f.read()
    complete = data[:data.rfind(b"\n") + 1]
    repaired = complete != data
    lines = complete.decode("utf-8", errors="replace").splitlines()
    header: tuple[str, ...] = ()
    rows: list[dict] = []
    if lines:
        header = tuple(next(csv.reader([lines[0]])))
        if not header or header[0] != "cell":
            raise ValueError(f"{path} is not a sweep results file (no 'cell' column)")
    seen = set()
    for number, line in enumerate(lines[1:], start=2):
        fields = next(csv.reader([line]), [])
        if len(fields) != len(header):
            if number == len(lines) and not repaired:
                # A whole line of the wrong shape at the end: a torn write that happened to
                # end where a line could; treat it as partial too.
                repaired = True
                complete = complete[:complete.rfind(b"\n", 0, len(complete) - 1) + 1]
                break
            raise ValueError(f"{path}: line {number} is damaged ({len(fields)} fields, "
                             f"expected {len(header)})")
        row = dict(zip(header, fields))
        if row["cell"] in seen:
            raise ValueError(f"{path}: cell {row['cell']} appears twice (line {number})")
        seen.add(row["cell"])
        rows.append(row)
    if repaired and repair:
        with open(path, "r+b") as f:
            f.truncate(len(complete))
            f.flush()
            os.fsync(f.fileno())
    return Results(header=header, rows=tuple(rows), repaired=repaired)


def check_compatible(path: str, results: Results, sweep: Sweep) -> None:
    """Refuses (ValueError, one line) to add this sweep's rows to a file of another config."""
    if not results.header:
        return
    if results.header != sweep.columns:
        raise ValueError(f"{path} has other columns than sweep {sweep.name!r} writes "
                         f"(another kind or domain?); use another --out")
    new = json.loads(sweep.fixed_json)
    in_use = {row.get("rules_id", "").partition("+policy:")[0] for row in results.rows}
    for fixed in {row["fixed"] for row in results.rows if row["fingerprint"] != sweep.fingerprint}:
        old = json.loads(fixed)
        # the same settings under another fingerprint: the row's hash or text was altered
        diffs = (fixed_changes(old, new, in_use)
                 or (["fingerprint differs"] if old == new else []))
        if diffs:
            raise ValueError(f"{path} holds rows of another configuration "
                             f"({'; '.join(diffs)}); use another --out or remove the file")


def fixed_changes(old: dict, new: dict, in_use: set[str] | None = None) -> list[str]:
    """The changes from fixed settings `old` to `new` that make their rows incompatible, one
    'key: old -> new' each. A rule set added or dropped is not one: the rows of the others
    keep their cells (a cell's id holds its rule set's identity), as growing a grid axis
    does; a named rule set whose rules changed is, while the file holds rows measured with
    the old rules (identities `in_use`; None: any)."""
    diffs = [f"{k}: {old.get(k)!r} -> {new.get(k)!r}" for k in sorted(set(old) | set(new))
             if k != "rulesets" and old.get(k) != new.get(k)]
    before, after = old.get("rulesets", {}), new.get("rulesets", {})
    return diffs + [f"rules {name}: {before[name]!r} -> {after[name]!r}"
                    for name in sorted(set(before) & set(after))
                    if before[name] != after[name] and (in_use is None or before[name] in in_use)]


def row_learner(row: dict) -> int | None:
    """The learner version a row depends on: a learn sweep's (its fixed settings'; 1 before
    versions), the one that learned an evaluate row's rules, None for rules from a file or
    no rules."""
    fixed = json.loads(row["fixed"])
    if fixed.get("kind") == "learn":
        return fixed.get("learner", 1)
    return learner_version(row.get("rules_id") or "")


def superseded(results: Results) -> list[dict]:
    """The rows of `results` that depend on another learner version than today's."""
    return [r for r in results.rows if row_learner(r) not in (None, version.LEARNER_VERSION)]


def superseded_path(out: str) -> str:
    return os.path.splitext(out)[0] + ".superseded.csv"


def set_aside_superseded(out: str) -> int:
    """Moves the rows of `out` that depend on another learner version than today's to
    `superseded_path(out)` (appended: nothing is lost) and returns how many: their cells
    (ids of the older rules) are not this sweep's, so they run again. The results file is
    rewritten atomically under its lock."""
    if not os.path.exists(out):
        return 0
    with locked(out):
        results = read_results(out, repair=True)
        stale = superseded(results)
        if not stale:
            return 0
        aside = superseded_path(out)
        if not os.path.exists(aside):
            write_header(aside, results.header)
        elif read_results(aside).header != results.header:
            raise ValueError(f"{aside} has other columns than {out}; move it away first")
        for row in stale:
            append_line(aside, format_line(results.header, row))
        moved = {r["cell"] for r in stale}
        kept = [r for r in results.rows if r["cell"] not in moved]
        atomic_write(out, "".join(format_line(results.header, r)
                                  for r in [dict(zip(results.header, results.header)), *kept]))
    return len(stale)


def format_line(columns: tuple[str, ...], row: dict) -> str:
    """One CSV line (JSON for lists and dicts, empty for None, no newline inside)."""
    def text(value: Any) -> str:
        if value is None:
            return ""
        if isinstance(value, (dict, list, tuple)):
            return canonical(value)
        if isinstance(value, float):
            return repr(value)
        return str(value).replace("\n", " ")

    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow([text(row.get(c)) for c in columns])
    return buffer.getvalue()


def append_line(path: str, line: str) -> None:
    """Appends one whole line with a single write, then flush + fsync (a kill loses at most
    this line, and then only as a partial line that `read_results` cuts off)."""
    with open(path, "a", encoding="utf-8", newline="") as f:
        f.write(line)
        f.flush()
        os.fsync(f.fileno())


@contextlib.contextmanager
def locked(path: str) -> Iterator[None]:
    """Only one sweep writes a results file at a time (two would duplicate cells)."""
    import fcntl

    with open(path, "a") as lock:  # the file itself: no lock files left behind
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(f"another sweep is writing {path}") from None
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def parse_number(text: str) -> float:
    """A CSV field as a float (empty -> nan)."""
    return float(text) if text not in ("", None) else math.nan


def workdir_of(out: str) -> str:
    """Where a sweep keeps its traces and learned rules: beside the CSV."""
    return os.path.splitext(out)[0] + ".work"


def write_meta(sweep: Sweep, out: str) -> None:
    """`NAME.meta.json` beside the CSV: what `plot` needs to draw the paper's figure."""
    meta = {"name": sweep.name, "kind": sweep.kind, "domain": sweep.domain,
            "figure": sweep.figure, "description": sweep.description, "plot": sweep.plot,
            "axes": list(sweep.axes), "source": sweep.source,
            # the learning recipes, for x axes read from them (plot.RECIPE_AXES)
            "rules": {name: r.recipe for name, r in sweep.rules.items() if r.recipe}}
    path = os.path.splitext(out)[0] + ".meta.json"
    atomic_write(path, json.dumps(meta, indent=2) + "\n")


def atomic_write(path: str, text: str) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_header(path: str, columns: tuple[str, ...]) -> None:
    """Starts a results file: its header line alone, on disk before any row."""
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(format_line(columns, {c: c for c in columns}))
        f.flush()
        os.fsync(f.fileno())
