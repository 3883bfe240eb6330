"""Resumable parameter sweeps: a TOML config -> a grid of cells -> one CSV row per finished cell.

A sweep is the unit in which the paper's figures are reproduced. Three things make a long
sweep safe to run on a laptop:

- every cell has a stable id (`cell`), the hash of its canonical settings, so a restarted
  sweep knows which cells are finished whatever order or grid it is given;
- every finished cell is appended to the CSV at once, as one `write` of one line, then
  flushed and fsync'ed, so a kill loses at most the cell that was running; a partially
  written last line (the only damage a kill can do) is detected and cut off on restart;
- every row carries the sweep's fixed settings (`fixed`) and their hash (`fingerprint`): a
  config change that would mix rows measured under other settings into the file (other
  episodes, rollout policy, rules file...) is refused with one line naming what differs.
  Growing the grid (a new particle count, a new seed) is not a change of that kind.

Paired comparisons come from `evaluate`: episode i with a given seed sees the same instance
whatever the planner config, so cells that differ only in knowledge are paired, and their
per-episode returns (JSON columns) give paired differences and CIs.

Config format (see experiments/README.md):

    [sweep]   name, kind ("evaluate" | "learn"), description, figure
    [domain]  name and fixed domain options (size, rocks, half_efficiency, layout, length)
    [planner] fixed planner settings (sims, particles, knowledge, rollout_knowledge,
              prior_form, prior_count, prior_value, prior_depth, exploration, max_depth,
              rules_engine)
    [run]     episodes, first_episode, seed, batch
    [rules]   NAME = "file.lp", NAME = {file = "x.lp", const = {n = 4}} (clingo's -c) or
              NAME = {learn recipe}; knowledge "rules:NAME" uses it
    [traces]  / [learn]  the learning step (learn sweeps and learned rule sets)
    [grid]    axes: a non-empty list per setting; the last listed varies fastest
    [plot]    x, y, baseline, title, log2
    [quick]   the same tables, deep-merged over the above by --quick
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import glob
import hashlib
import io
import itertools
import json
import math
import os
import time
import tomllib
from collections.abc import Callable, Iterator
from typing import Any

import domains
from pomcp_jax import shipped
from pomcp_jax.config import PRIOR_FORM_DEFAULTS
from pomcp_jax.progress import Progress

KINDS = ("evaluate", "learn")
TABLES = ("sweep", "domain", "planner", "run", "rules", "traces", "learn", "grid", "plot",
          "quick")
PLANNER_KEYS = ("sims", "particles", "knowledge", "rollout_knowledge", "prior_form",
                "prior_count", "prior_value", "prior_depth", "exploration", "max_depth",
                "rules_engine")
PRIOR_KEYS = ("prior_form", "prior_count", "prior_value", "prior_depth")
RUN_KEYS = ("episodes", "first_episode", "seed", "batch")
PLANNER_DEFAULTS = {"sims": 4096, "particles": None, "knowledge": "legal",
                    "rollout_knowledge": "legal", "prior_form": None,
                    "prior_count": 10.0, "prior_value": None, "prior_depth": None,
                    "exploration": None, "max_depth": None, "rules_engine": "compiled"}
RUN_DEFAULTS = {"episodes": 50, "first_episode": 0, "seed": 0, "batch": None}
# The learning step: traces are generated once per recipe, then `learn` runs on them.
TRACE_KEYS = ("sims", "episodes", "seed", "knowledge", "domain")
TRACE_DEFAULTS = {"sims": 32768, "episodes": 1000, "seed": 1000, "knowledge": "legal",
                  "domain": None}
LEARN_KEYS = ("select", "fraction", "seed", "max_body", "conflict_limit", "time_limit", "bias",
              "extra")
# A sweep learns under a conflict limit with a generous time limit, so its rules (and every
# row that uses them) are the same on any machine under any load: under the learner's
# default wall-clock limit, a loaded machine proved fewer heads optimal and learned other
# rules from the same examples (measured on the rocksample quick presets).
LEARN_DEFAULTS = {"select": "above_mean", "fraction": 1.0, "seed": 0, "max_body": None,
                  "conflict_limit": 20000, "time_limit": 300.0, "bias": None, "extra": []}
SELECTIONS = ("above_mean", "below_mean", "all")
PLOT_KEYS = ("x", "y", "baseline", "title", "log2", "xlabel", "ylabel")
BASIC_KNOWLEDGE = ("pure", "legal", "preferred")
FLOAT_KEYS = ("prior_count", "prior_value", "exploration", "half_efficiency", "fraction")
# Settings that change how a cell is run but not its numbers: not part of the cell id.
NOT_IDENTITY = ("batch",)

EVALUATE_METRICS = ("n", "discounted_return_mean", "discounted_return_std",
                    "discounted_return_stderr", "undiscounted_return_mean",
                    "undiscounted_return_std", "undiscounted_return_stderr", "steps_mean",
                    "depletions", "compile_s", "run_s", "sims_per_s", "workers", "finished_at")
EVALUATE_JSON = ("resolved", "versions", "discounted_returns", "undiscounted_returns",
                 "steps")
LEARN_METRICS = ("examples", "uncovered_pct", "distance", "learn_s", "finished_at")
LEARN_JSON = ("metrics", "versions")


# ---- config ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RuleSet:
    """A rule file given by path (`sha` of its text) or learned from traces (`recipe`)."""

    name: str
    path: str | None = None
    sha: str | None = None
    recipe: dict | None = None
    consts: tuple[tuple[str, int], ...] = ()  # `const = {NAME = VALUE}`: clingo's -c

    @property
    def identity(self) -> str:
        """What a cell's id depends on: the file's text, or the learning recipe."""
        return self.sha if self.path else "learn:" + digest(self.recipe)


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A validated sweep config. `fixed` holds every setting that is not a grid axis."""

    name: str
    kind: str
    domain: str
    fixed: dict
    grid: tuple[tuple[str, tuple], ...]
    rules: dict[str, RuleSet]
    traces: dict
    learn: dict
    plot: dict
    description: str = ""
    figure: str = ""
    source: str = ""

    @property
    def axes(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.grid)

    @property
    def setting_keys(self) -> tuple[str, ...]:
        """The CSV's setting columns, in order."""
        if self.kind == "learn":
            keys = ("domain", *domain_options(self.domain), "traces", "select", "fraction",
                    "seed")
        else:
            keys = ("domain", *domain_options(self.domain), "sims", "particles", "knowledge",
                    "rules", "rules_id", "rollout_knowledge", "prior_form", "prior_count",
                    "prior_value", "prior_depth", "exploration", "max_depth", "rules_engine",
                    "seed", "episodes",
                    "first_episode")
        return keys

    @property
    def columns(self) -> tuple[str, ...]:
        metrics = (LEARN_METRICS + LEARN_JSON if self.kind == "learn"
                   else EVALUATE_METRICS + EVALUATE_JSON)
        return ("cell", "sweep", *self.setting_keys, *metrics, "fingerprint", "fixed")

    @property
    def fixed_json(self) -> str:
        """The canonical text of the fixed settings (stored in every row)."""
        rules = {name: r.identity for name, r in sorted(self.rules.items())}
        learning = ({"traces": self.traces, "learn": self.learn}
                    if self.kind == "learn" else {})
        return canonical({"kind": self.kind, "domain": self.domain, "axes": sorted(self.axes),
                          **{k: v for k, v in self.fixed.items() if k not in NOT_IDENTITY},
                          "rulesets": rules, **learning})

    @property
    def fingerprint(self) -> str:
        return digest(self.fixed_json)

    def cells(self) -> list[Cell]:
        """Every cell of the grid, in grid order (the last axis varies fastest)."""
        names = self.axes
        values = [v for _, v in self.grid]
        cells = (self._cell(dict(zip(names, combo))) for combo in itertools.product(*values))
        # Points that differ only in settings their knowledge ignores are one cell, run once.
        return list({cell.id: cell for cell in cells}.values())

    def _cell(self, point: dict) -> Cell:
        s = {**self.fixed, **point}
        s["domain"] = self.domain
        s = normalized(s)
        if self.kind == "learn":
            s["traces"] = digest(self.trace_recipe(s))[:16]
            settings = {k: s.get(k) for k in self.setting_keys}
            return Cell(settings=settings, sweep=self.name, extra={"batch": None})
        knowledge = s["knowledge"]
        rules = None
        if knowledge.startswith(("rules", "policy")):
            base, _, rules = knowledge.partition(":")
            rules = rules or next(iter(self.rules))
            s["knowledge"] = f"{base}:{rules}"
        s["rules"] = rules
        s["rules_id"] = self.rules[rules].identity if rules else None
        s.update(dict.fromkeys(ignored_prior_settings(knowledge, s["prior_form"])))
        settings = {k: s.get(k) for k in self.setting_keys}
        return Cell(settings=settings, sweep=self.name, extra={"batch": s.get("batch")})

    def trace_recipe(self, settings: dict) -> dict:
        """The trace recipe of a learn cell: the cell's domain, then [traces]."""
        options = {k: settings.get(k) for k in domain_options(self.domain)}
        return trace_recipe(self.domain, options, self.traces)


def trace_recipe(domain: str, options: dict, traces: dict) -> dict:
    """What a trace file depends on: the domain (`traces.domain` overrides options, e.g. the
    training grid size) and the planner settings of [traces]."""
    options = {k: v for k, v in {**options, **(traces.get("domain") or {})}.items()
               if v is not None}
    return {"domain": domain, "options": options,
            **{k: traces[k] for k in TRACE_KEYS if k != "domain"}}


@dataclasses.dataclass(frozen=True)
class Cell:
    """One point of the grid: `settings` are the CSV's setting columns."""

    settings: dict
    sweep: str
    extra: dict = dataclasses.field(default_factory=dict)

    @property
    def id(self) -> str:
        return digest(canonical(self.settings))[:16]

    def label(self) -> str:
        shown = {k: v for k, v in self.settings.items()
                 if v is not None and k not in ("domain", "rules_id", "traces")}
        return " ".join(f"{k}={v}" for k, v in shown.items())


def ignored_prior_settings(knowledge: str, prior_form: str | None) -> tuple[str, ...]:
    """The prior settings a cell of `knowledge` (e.g. "legal", "rules:paper") does not use:
    all of them without a tree prior, the prior value under forms other than visits. A
    sweep leaves them empty, so points that differ only there are one cell."""
    base = knowledge.partition(":")[0]
    if base in ("pure", "legal"):
        return PRIOR_KEYS
    form = prior_form or PRIOR_FORM_DEFAULTS.get(base, "visits")
    return () if form == "visits" else ("prior_value",)


def normalized(settings: dict) -> dict:
    """10 and 10.0 are the same setting, hence the same cell and the same fingerprint; a
    prior depth of "all" (TOML has no null) is None, the prior at every node."""
    out = dict(settings)
    if out.get("prior_depth") == "all":
        out["prior_depth"] = None
    for key in FLOAT_KEYS:
        if isinstance(out.get(key), int) and not isinstance(out.get(key), bool):
            out[key] = float(out[key])
    return out


def canonical(obj: Any) -> str:
    """JSON with sorted keys and no whitespace: the text a hash is taken of."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def digest(obj: Any) -> str:
    text = obj if isinstance(obj, str) else canonical(obj)
    return hashlib.sha256(text.encode()).hexdigest()


def load(path: str, quick: bool = False) -> Sweep:
    """The sweep described by the TOML file at `path` (its [quick] preset merged if `quick`).

    Raises ValueError with one line (naming the file) for anything wrong in it.
    """
    try:
        with open(path, "rb") as f:
            raw = tomllib.load(f)
    except FileNotFoundError:
        raise ValueError(f"sweep config not found: {path}") from None
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path}: not valid TOML: {error}") from None
    try:
        return from_dict(raw, quick=quick, source=path)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def from_dict(raw: dict, quick: bool = False, source: str = "") -> Sweep:
    """The sweep a parsed config describes (used by `load` and by `pipeline`)."""
    _only(raw, TABLES, "table")
    for table in TABLES:
        if table in raw and not isinstance(raw[table], dict):
            raise ValueError(f"[{table}] must be a table")
    if quick:
        if "quick" not in raw:
            raise ValueError("no [quick] preset")
        _only(raw["quick"], TABLES[:-1], "table in [quick]")
        raw = _merge({k: v for k, v in raw.items() if k != "quick"}, raw["quick"])
    head = raw.get("sweep", {})
    _only(head, ("name", "kind", "description", "figure"), "key in [sweep]")
    name = head.get("name") or os.path.splitext(os.path.basename(source))[0] or "sweep"
    kind = head.get("kind", "evaluate")
    if kind not in KINDS:
        raise ValueError(f"unknown sweep kind {kind!r}; choose from {', '.join(KINDS)}")
    dom = dict(raw.get("domain", {}))
    domain = dom.pop("name", None)
    if domain is None:
        raise ValueError(f"[domain] needs a name: one of {', '.join(domains.DOMAINS)} or "
                         "package.module:factory")
    try:
        options = domain_options(str(domain))
    except ValueError as error:
        raise ValueError(f"[domain] name: {error}") from None
    _only(dom, options, f"option of domain {domain!r}")
    planner, run = raw.get("planner", {}), raw.get("run", {})
    _only(planner, PLANNER_KEYS, "key in [planner]")
    _only(run, RUN_KEYS, "key in [run]")
    traces = _with_defaults(raw.get("traces", {}), TRACE_DEFAULTS, "[traces]")
    learn = _with_defaults(raw.get("learn", {}), LEARN_DEFAULTS, "[learn]")
    plot = raw.get("plot", {})
    _only(plot, PLOT_KEYS, "key in [plot]")
    if kind == "learn":
        fixed = {**{k: None for k in options}, **dom, "select": learn["select"],
                 "fraction": learn["fraction"], "seed": learn["seed"]}
        axis_keys = (*options, "select", "fraction", "seed")
    else:
        fixed = {**{k: None for k in options}, **dom, **PLANNER_DEFAULTS, **planner,
                 **RUN_DEFAULTS, **run}
        axis_keys = (*options, *PLANNER_KEYS, "seed")
    grid = _grid(raw.get("grid", {}), axis_keys)
    for axis, _ in grid:
        if axis in dom or axis in planner or axis in run:
            raise ValueError(f"{axis!r} is both a grid axis and a fixed setting")
        fixed.pop(axis, None)
    rules = _rulesets(raw.get("rules", {}), source)
    sweep = Sweep(name=name, kind=kind, domain=domain, fixed=normalized(fixed), grid=grid,
                  rules=rules, traces=traces, learn=learn, plot=plot,
                  description=head.get("description", ""), figure=head.get("figure", ""),
                  source=source)
    _check_values(sweep)
    return sweep


def _only(table: dict, allowed: tuple, what: str) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ValueError(f"unknown {what} {unknown[0]!r}; expected one of {', '.join(allowed)}")


def _with_defaults(table: dict, defaults: dict, where: str) -> dict:
    _only(table, tuple(defaults), f"key in {where}")
    return {**defaults, **table}


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for key, value in over.items():
        out[key] = (_merge(out[key], value) if isinstance(value, dict)
                    and isinstance(out.get(key), dict) else value)
    return out


def _grid(table: dict, allowed: tuple) -> tuple[tuple[str, tuple], ...]:
    _only(table, allowed, "grid axis")
    axes = []
    for axis, values in table.items():
        if not isinstance(values, list) or not values:
            raise ValueError(f"grid axis {axis!r} must be a non-empty list")
        if len(set(map(canonical, values))) != len(values):
            raise ValueError(f"grid axis {axis!r} repeats a value")
        axes.append((axis, tuple(values)))
    if not axes:
        raise ValueError("empty grid: [grid] needs at least one axis")
    return tuple(axes)


def _rulesets(table: dict, source: str) -> dict[str, RuleSet]:
    out = {}
    for name, spec in table.items():
        if isinstance(spec, str):
            path = _find_file(spec, source)
            with open(path, "rb") as f:
                out[name] = RuleSet(name, path=spec, sha=digest(f.read().decode()))
        elif isinstance(spec, dict) and "file" in spec:  # {file = "x.lp", const = {n = 4}}
            _only(spec, ("file", "const"), f"key in [rules.{name}]")
            consts = spec.get("const", {})
            if not isinstance(consts, dict) or not all(
                    isinstance(v, int) and not isinstance(v, bool) for v in consts.values()):
                raise ValueError(f"[rules.{name}] const must be a table of integers, e.g. "
                                 "const = {num_rocks = 4}")
            path = _find_file(spec["file"], source)
            with open(path, "rb") as f:
                text = f.read().decode()
            pairs = tuple(sorted(consts.items()))
            out[name] = RuleSet(name, path=spec["file"], consts=pairs,
                                sha=digest(text + canonical(dict(pairs))) if pairs
                                else digest(text))
        elif isinstance(spec, dict):
            _only(spec, ("traces", "learn"), f"key in [rules.{name}]")
            traces = _with_defaults(spec.get("traces", {}), TRACE_DEFAULTS,
                                    f"[rules.{name}.traces]")
            learn = _with_defaults(spec.get("learn", {}), LEARN_DEFAULTS,
                                   f"[rules.{name}.learn]")
            out[name] = RuleSet(name, recipe={"traces": traces, "learn": learn})
        else:
            # A user error (one line from the CLI), hence ValueError.
            raise ValueError(
                f"[rules] {name} must be a file name or a learning table")
    return out


def _find_file(path: str, source: str) -> str:
    """`path` as given (relative to the working directory), else a shipped file, else
    relative to the config."""
    found = shipped.find(path)  # `path` itself when it exists
    if os.path.exists(found):
        return found
    beside = os.path.join(os.path.dirname(source), path)
    if source and os.path.exists(beside):
        return beside
    raise ValueError(f"rules file not found: {path}")


def _check_values(sweep: Sweep) -> None:
    """Catches impossible settings now, not hours into the sweep."""
    from pomcp_jax.config import ROLLOUT_KNOWLEDGE

    if sweep.kind == "evaluate":
        axis = dict(sweep.grid).get("knowledge", (sweep.fixed.get("knowledge"),))
        for knowledge in axis:
            _check_knowledge(knowledge, sweep.rules)
    cells = sweep.cells()
    for cell in cells:
        s = cell.settings
        if sweep.kind == "learn":
            if s["select"] not in SELECTIONS:
                raise ValueError(f"unknown selection {s['select']!r}; choose from "
                                 f"{', '.join(SELECTIONS)}")
            if not (isinstance(s["fraction"], (int, float)) and 0 < s["fraction"] <= 1):
                raise ValueError(f"fraction must be in (0, 1], got {s['fraction']!r}")
            continue
        if s["rollout_knowledge"] not in ROLLOUT_KNOWLEDGE:
            raise ValueError(f"unknown rollout knowledge {s['rollout_knowledge']!r}")
        for key in ("sims", "episodes"):
            if not isinstance(s[key], int) or s[key] < 1:
                raise ValueError(f"{key} must be a positive integer, got {s[key]!r}")
    for selection in [sweep.learn["select"]] + [r.recipe["learn"]["select"]
                                                 for r in sweep.rules.values() if r.recipe]:
        if selection not in SELECTIONS:
            raise ValueError(f"unknown selection {selection!r}; choose from "
                             f"{', '.join(SELECTIONS)}")
    ids = [c.id for c in cells]
    if len(set(ids)) != len(ids):
        raise ValueError("two grid points describe the same cell")


def _check_knowledge(knowledge: Any, rules: dict) -> None:
    """`knowledge` is basic, rules:NAME of a [rules] set, or policy:NAME: the policy network
    trained on the traces and selection of the learned rule set NAME."""
    if not isinstance(knowledge, str) or not (knowledge in BASIC_KNOWLEDGE or knowledge.split(
            ":")[0] in ("rules", "policy")):
        raise ValueError(f"unknown knowledge {knowledge!r}; choose from pure, legal, "
                         "preferred, rules:NAME, policy:NAME")
    name = knowledge.partition(":")[2]
    if knowledge.startswith("policy") and not (name in rules and rules[name].recipe):
        raise ValueError(f"knowledge {knowledge!r} needs a learned rule set of [rules] "
                         "(one with a traces recipe): the policy trains on its examples")
    if knowledge == "rules" and len(rules) != 1:
        raise ValueError("knowledge 'rules' needs exactly one rule set in [rules]; "
                         "name one as rules:NAME")
    if name and name not in rules:
        raise ValueError(f"knowledge {knowledge!r} names no rule set of [rules] "
                         f"(have: {', '.join(rules) or 'none'})")


# ---- the results file ------------------------------------------------------------------------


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
    for row in results.rows:
        if row["fingerprint"] != sweep.fingerprint:
            old, new = json.loads(row["fixed"]), json.loads(sweep.fixed_json)
            diffs = [f"{k}: {old.get(k)!r} -> {new.get(k)!r}"
                     for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
            raise ValueError(f"{path} holds rows of another configuration "
                             f"({'; '.join(diffs) or 'fingerprint differs'}); "
                             f"use another --out or remove the file")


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


# ---- running ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Context:
    """What a cell runner gets besides the cell: workers, the sweep, its scratch folder."""

    sweep: Sweep
    workers: int
    workdir: str
    progress: bool = False
    verify: bool = True  # check each rule file against clingo before planning with it


CellRunner = Callable[[Cell, Context], dict]


@dataclasses.dataclass(frozen=True)
class Report:
    total: int
    skipped: int
    ran: int
    out: str
    repaired: bool
    seconds: float


def parse_only(items: list[str]) -> dict[str, set[str]]:
    """`["knowledge=legal,rules:paper", "sims=256"]` -> {setting: allowed values as text}."""
    only: dict[str, set[str]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        if not sep or not key or not values:
            raise ValueError(f"--only takes SETTING=V1,V2, got {item!r}")
        only.setdefault(key.strip(), set()).update(v.strip() for v in values.split(","))
    return only


def select(sweep: Sweep, only: dict[str, set[str]] | None) -> list[Cell]:
    """The cells of `sweep` whose settings match `only` (all cells when None)."""
    cells = sweep.cells()
    if not only:
        return cells
    for key in only:
        if key not in sweep.setting_keys:
            raise ValueError(f"--only: no setting {key!r}; have {', '.join(sweep.setting_keys)}")
    def text(value: Any) -> str:
        return "" if value is None else (repr(value) if isinstance(value, float) else str(value))
    picked = [c for c in cells
              if all(text(c.settings[k]) in v or str(c.settings[k]) in v
                     for k, v in only.items())]
    if not picked:
        raise ValueError("--only matches no cell of the grid")
    return picked


def run(sweep: Sweep, out: str, *, runner: CellRunner | None = None, workers: int = 1,
        progress: bool = True, log: Callable[[str], None] | None = None,
        only: dict[str, set[str]] | None = None, verify: bool = True) -> Report:
    """Runs every cell of `sweep` (or those matching `only`) not yet in `out`, appending each
    row as it finishes.

    `runner(cell, context) -> metrics` defaults to `evaluate_cell` / `learn_cell` by kind;
    tests inject a cheap one. `verify` False skips the check of each rule file against
    clingo before planning with it.
    """
    log = log or (lambda text: None)
    runner = runner or (learn_cell if sweep.kind == "learn" else evaluate_cell)
    directory = os.path.dirname(out)
    if directory:
        os.makedirs(directory, exist_ok=True)
    t0 = time.perf_counter()
    with locked(out):
        results = read_results(out, repair=True)
        if results.repaired:
            log(f"{out}: dropped a partially written last line")
        check_compatible(out, results, sweep)
        if not results.header:
            with open(out, "w", encoding="utf-8", newline="") as f:
                f.write(format_line(sweep.columns, {c: c for c in sweep.columns}))
                f.flush()
                os.fsync(f.fileno())
        write_meta(sweep, out)
        cells = select(sweep, only)
        todo = [c for c in cells if c.id not in results.cells]
        if len(todo) < len(cells):
            log(f"{len(cells) - len(todo)} of {len(cells)} cells already in {out}; "
                f"running {len(todo)}")
        context = Context(sweep=sweep, workers=workers, workdir=workdir_of(out),
                          verify=verify)
        with Progress(len(todo), "cells", enabled=progress and bool(todo)) as bar:
            for cell in todo:
                metrics = runner(cell, context)
                row = {"cell": cell.id, "sweep": sweep.name, **cell.settings, **metrics,
                       "fingerprint": sweep.fingerprint, "fixed": sweep.fixed_json,
                       "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S")}
                append_line(out, format_line(sweep.columns, row))
                bar.update(1)
    return Report(total=len(cells), skipped=len(cells) - len(todo), ran=len(todo), out=out,
                  repaired=results.repaired, seconds=time.perf_counter() - t0)


def workdir_of(out: str) -> str:
    """Where a sweep keeps its traces and learned rules: beside the CSV."""
    return os.path.splitext(out)[0] + ".work"


def write_meta(sweep: Sweep, out: str) -> None:
    """`NAME.meta.json` beside the CSV: what `plot` needs to draw the paper's figure."""
    meta = {"name": sweep.name, "kind": sweep.kind, "domain": sweep.domain,
            "figure": sweep.figure, "description": sweep.description, "plot": sweep.plot,
            "axes": list(sweep.axes), "source": sweep.source}
    path = os.path.splitext(out)[0] + ".meta.json"
    atomic_write(path, json.dumps(meta, indent=2) + "\n")


def atomic_write(path: str, text: str) -> None:
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def domain_options(name: str) -> tuple[str, ...]:
    """The option keys of domain `name`, registered or `package.module:factory`."""
    return tuple(domains.spec(name).options)


def domain_of(sweep: Sweep, settings: dict):
    return domains.make(sweep.domain, **{k: settings.get(k)
                                         for k in domain_options(sweep.domain)})


def evaluate_cell(cell: Cell, context: Context) -> dict:
    """One `evaluate` call: the cell's paired episodes, summary and per-episode returns."""
    from pomcp_jax.config import PlannerConfig, RulePrior
    from pomcp_jax.evaluate import evaluate

    s = cell.settings
    domain = domain_of(context.sweep, s)
    rules = policy = None
    knowledge = s["knowledge"].partition(":")[0]
    if knowledge == "rules":
        ruleset = context.sweep.rules[s["rules"]]
        rules = RulePrior.from_file(rules_path(ruleset, context), domain.signature,
                                    domain.num_actions, s["rules_engine"],
                                    consts=dict(ruleset.consts), verify=context.verify)
    if knowledge == "policy":
        from pomcp_jax.neural import PolicyPrior

        policy = PolicyPrior.from_file(
            learned_path(context.sweep.rules[s["rules"]], context, "policy"), domain.name,
            domain.signature, domain.num_actions)
    config = PlannerConfig(
        num_simulations=s["sims"], num_particles=s["particles"], tree_knowledge=knowledge,
        rollout_knowledge=s["rollout_knowledge"], exploration=s["exploration"],
        rules=rules, policy=policy, max_depth=s["max_depth"],
        **{k: s[k] for k in PRIOR_KEYS if s[k] is not None})
    evaluation = evaluate(domain, config, seed=s["seed"], episodes=s["episodes"],
                          batch=cell.extra.get("batch"), first_episode=s["first_episode"],
                          workers=context.workers, progress=context.progress)
    summary = evaluation.summary()
    r = evaluation.results
    return {
        "n": summary["episodes"],
        **{k: summary[k] for k in EVALUATE_METRICS if k in summary and k != "n"},
        "resolved": summary["config"], "versions": summary["versions"],
        "discounted_returns": [round(float(x), 6) for x in r.discounted_return],
        "undiscounted_returns": [round(float(x), 6) for x in r.undiscounted_return],
        "steps": [int(x) for x in r.steps],
    }


# ---- the learning step -----------------------------------------------------------------------


def cli(argv: list[str]) -> str:
    """Runs a `pomcp-jax` command in this process and returns what it printed; a failure
    is a one-line ValueError (the command's own error line, or its last output line)."""
    from pomcp_jax import cli as _cli

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = _cli.main(argv)
        except SystemExit as exit_:  # argparse
            status = exit_.code if isinstance(exit_.code, int) else 2
    if status not in (0, None):
        lines = [ln for ln in (err.getvalue() + out.getvalue()).splitlines() if ln.strip()]
        errors = [ln for ln in lines if "error" in ln] or lines
        last = errors[-1] if errors else f"exit status {status}"
        raise ValueError(f"`pomcp-jax {argv[0]}` failed: {last}")
    return out.getvalue()


def domain_argv(domain: str, options: dict) -> list[str]:
    argv = ["--domain", domain]
    for key, value in options.items():
        if value is not None:
            argv += ["--" + key.replace("_", "-"), str(value)]
    return argv


def _made(workdir: str, kind: str, name: str) -> str | None:
    """An existing `kind/name` file of this sweep's workdir or of another sweep's beside it.

    Files are named by the hash of their recipe, so another sweep's is the same file: the
    RockSample study's two sweeps train on the same traces, an hour of simulation.
    """
    own = os.path.join(workdir, kind, name)
    if os.path.exists(own):
        return own
    others = glob.glob(os.path.join(glob.escape(os.path.dirname(workdir) or "."), "*.work",
                                    kind, glob.escape(name)))
    return min(others, default=None)


def trace_file(recipe: dict, workdir: str, workers: int, progress: bool = False) -> str:
    """The trace file of `recipe`, generated once (atomically) and reused."""
    name = digest(recipe)[:16] + ".npz"
    if made := _made(workdir, "traces", name):
        return made
    path = os.path.join(workdir, "traces", name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = path[:-4] + f".tmp{os.getpid()}.npz"
    argv = ["trace", *domain_argv(recipe["domain"], recipe["options"]),
            "--sims", str(recipe["sims"]), "--episodes", str(recipe["episodes"]),
            "--seed", str(recipe["seed"]), "--tree-knowledge", recipe["knowledge"],
            "--workers", str(workers), "--out", tmp]
    if not progress:
        argv.append("--no-progress")
    cli(argv)
    os.replace(tmp, path)
    return path


def learn_argv(domain: str, options: dict, traces: str, learn: dict, out: str) -> list[str]:
    argv = ["learn", *domain_argv(domain, options), "--traces", traces, "--out", out,
            *_selection_argv(learn)]
    for key in ("max_body", "conflict_limit", "time_limit", "bias"):
        if learn.get(key) is not None:
            argv += ["--" + key.replace("_", "-"), str(learn[key])]
    return argv + [str(a) for a in learn.get("extra", [])]


def policy_argv(domain: str, options: dict, traces: str, learn: dict, out: str) -> list[str]:
    """`train-policy` on the steps `learn_argv` would learn from (its selection and
    fraction; the learner's own options do not apply)."""
    return ["train-policy", *domain_argv(domain, options), "--traces", traces, "--out", out,
            *_selection_argv(learn)]


def _selection_argv(learn: dict) -> list[str]:
    """The options that choose the learning examples (episodes, then a share of steps)."""
    argv = []
    if learn.get("select") and learn["select"] != "above_mean":
        argv += ["--select", learn["select"].replace("_", "-")]
    if learn.get("fraction") not in (None, 1, 1.0):
        argv += ["--fraction", str(learn["fraction"]), "--seed", str(learn.get("seed", 0))]
    return argv


# what a learned rule set's recipe makes: (folder, file suffix, argv builder)
_LEARNED = {"rules": ("rules", ".lp", learn_argv),
            "policy": ("policies", ".npz", policy_argv)}


def learned_rules(recipe: dict, domain: str, options: dict, workdir: str, workers: int,
                  what: str = "rules") -> str:
    """The rule file (what="rules") or policy network file (what="policy") learned by
    `recipe` ({traces, learn}) from the same traces, made once and reused."""
    folder, suffix, argv = _LEARNED[what]
    traces_recipe = trace_recipe(domain, options, recipe["traces"])
    options = traces_recipe["options"]  # the training domain
    key = {"domain": domain, "options": options, **recipe}
    name = digest(key)[:16] + suffix
    if made := _made(workdir, folder, name):
        return made
    path = os.path.join(workdir, folder, name)
    traces = trace_file(traces_recipe, workdir, workers)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    tmp = path[:-len(suffix)] + f".tmp{os.getpid()}{suffix}"
    cli(argv(domain, options, traces, recipe["learn"], tmp))
    os.replace(tmp, path)
    return path


def rules_path(ruleset: RuleSet, context: Context) -> str:
    """The file of a rule set; a learned one is learned on first use (training domain =
    the sweep's fixed domain options, overridden by the recipe's traces.domain)."""
    if ruleset.path:
        return _find_file(ruleset.path, context.sweep.source)
    return learned_path(ruleset, context, "rules")


def learned_path(ruleset: RuleSet, context: Context, what: str) -> str:
    """`learned_rules` of a learned rule set in the sweep's training domain."""
    sweep = context.sweep
    options = {k: sweep.fixed.get(k) for k in domain_options(sweep.domain)}
    options = {k: v for k, v in options.items() if v is not None}
    return learned_rules(ruleset.recipe, sweep.domain, options, context.workdir,
                         context.workers, what)


def learn_cell(cell: Cell, context: Context) -> dict:
    """A learn sweep's cell: learn from a fraction of the examples and compare with the rules
    learned from all of them (the paper's Fig. 4a/b)."""
    sweep, s = context.sweep, cell.settings
    options = {k: s.get(k) for k in domain_options(sweep.domain) if s.get(k) is not None}
    recipe = sweep.trace_recipe(s)
    traces = trace_file(recipe, context.workdir, context.workers)
    full = {**sweep.learn, "select": s["select"], "fraction": 1.0}
    reference = learned_rules({"traces": sweep.traces, "learn": full}, sweep.domain,
                              options, context.workdir, context.workers)
    base = os.path.join(context.workdir, "cells", cell.id)
    os.makedirs(os.path.dirname(base), exist_ok=True)
    learn = {**sweep.learn, "select": s["select"], "fraction": s["fraction"],
             "seed": s["seed"]}
    argv = learn_argv(sweep.domain, options, traces, learn, base + ".lp")
    t0 = time.perf_counter()
    cli(argv + ["--reference", reference, "--json", base + ".json"])
    seconds = time.perf_counter() - t0
    with open(base + ".json") as f:
        metrics = json.load(f)
    from pomcp_jax.evaluate import versions

    uncovered = metrics.get("uncovered_fraction")
    return {"examples": metrics.get("examples_raw"),
            "uncovered_pct": None if uncovered is None else 100.0 * uncovered,
            "distance": metrics.get("distance_normalized"),
            "learn_s": seconds, "metrics": metrics, "versions": versions()}


def parse_number(text: str) -> float:
    """A CSV field as a float (empty -> nan)."""
    return float(text) if text not in ("", None) else math.nan
