"""A sweep's config: the TOML schema, its validation, the grid of cells and their ids.

Every cell has a stable id (`Cell.id`), the hash of its canonical settings, so a restarted
sweep knows which cells are finished whatever order or grid it is given. Every row carries
the sweep's fixed settings (`Sweep.fixed_json`) and their hash (`Sweep.fingerprint`), which
the results file (`pomcp_jax.sweep.store`) checks before adding rows to it.

Config format (see experiments/README.md):

    [sweep]   name, kind ("evaluate" | "learn"), description, figure
    [domain]  name and fixed domain options (size, rocks, half_efficiency, layout, length)
    [planner] fixed planner settings (sims, particles, knowledge, rollout_knowledge,
              prior_form, prior_count, prior_value, prior_depth, exploration, max_depth,
              rules_engine)
    [run]     episodes, first_episode, seed, batch
    [rules]   NAME = "file.lp", NAME = {file = "x.lp", const = {n = 4}} (clingo's -c) or
              NAME = {learn recipe}; knowledge "rules:NAME" uses it ("policy:NAME", a
              learned one's policy network)
    [traces]  / [learn]  the learning step (learn sweeps and learned rule sets)
    [grid]    axes: a non-empty list per setting; the last listed varies fastest
    [plot]    x, y, baseline, title, log2
    [quick]   the same tables, deep-merged over the above by --quick
"""
from __future__ import annotations

import dataclasses
import itertools
import os
import tomllib
from typing import Any

import domains
from pomcp_jax import shipped
from pomcp_jax.config import DEFAULT_SIMS, PRIOR_FORM_DEFAULTS
from pomcp_jax.learn import version
from pomcp_jax.learn.rule_file import PROVE, STRATEGIES, LearnOptions
from pomcp_jax.sweep.identity import canonical, digest, rules_identity

KINDS = ("evaluate", "learn")
TABLES = ("sweep", "domain", "planner", "run", "rules", "traces", "learn", "grid", "plot",
          "quick")
PLANNER_KEYS = ("sims", "particles", "knowledge", "rollout_knowledge", "prior_form",
                "prior_count", "prior_value", "prior_depth", "exploration", "max_depth",
                "rules_engine")
PRIOR_KEYS = ("prior_form", "prior_count", "prior_value", "prior_depth")
RUN_KEYS = ("episodes", "first_episode", "seed", "batch")
PLANNER_DEFAULTS = {"sims": DEFAULT_SIMS, "particles": None, "knowledge": "legal",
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
# `extra` in a learn table: further learner options, written as `pomcp-jax learn` takes
# them, e.g. ["--penalty", "0", "--strategy", "bb"].
EXTRA_LEARN_OPTIONS = {"--quantile": ("quantile", float), "--penalty": ("penalty", int),
                       "--strategy": ("strategy", str), "--time-budget": ("time_budget", float),
                       "--workers": ("workers", int), "--prove": ("prove", str)}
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


@dataclasses.dataclass(frozen=True)
class RuleSet:
    """A rule file given by path (`sha`: its `rules_identity`) or learned from traces
    (`recipe`)."""

    name: str
    path: str | None = None
    sha: str | None = None
    recipe: dict | None = None
    consts: tuple[tuple[str, int], ...] = ()  # `const = {NAME = VALUE}`: clingo's -c

    @property
    def identity(self) -> str:
        """What a cell's id depends on: the file's text, or the learning recipe and the
        learner's version (`learn@VERSION:HASH`)."""
        if self.path:
            return self.sha
        return f"learn@{version.LEARNER_VERSION}:" + digest(self.recipe)


def learner_version(rules_id: str) -> int | None:
    """The learner version of a row's `rules_id` (`RuleSet.identity`, a policy's suffix
    allowed): None for a rule file; 1 for `learn:HASH`, the form before versions."""
    if rules_id.startswith("learn:"):
        return 1
    if rules_id.startswith("learn@"):
        return int(rules_id[len("learn@"):].partition(":")[0])
    return None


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
            keys = ("domain", *domains.option_names(self.domain), "traces", "select", "fraction",
                    "seed")
        else:
            keys = ("domain", *domains.option_names(self.domain), "sims", "particles", "knowledge",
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
        learning = ({"traces": self.traces, "learn": self.learn,
                     "learner": version.LEARNER_VERSION} if self.kind == "learn" else {})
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
        if knowledge.startswith("policy"):  # the network's training options too
            from pomcp_jax.neural.train import default_options

            s["rules_id"] += f"+policy:{digest(default_options())[:16]}"
        s.update(dict.fromkeys(ignored_prior_settings(knowledge, s["prior_form"])))
        settings = {k: s.get(k) for k in self.setting_keys}
        return Cell(settings=settings, sweep=self.name, extra={"batch": s.get("batch")})

    def trace_recipe(self, settings: dict) -> dict:
        """The trace recipe of a learn cell: the cell's domain, then [traces]."""
        options = {k: settings.get(k) for k in domains.option_names(self.domain)}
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


def learn_options(learn: dict) -> LearnOptions:
    """The learner options of a learn table (its keys over LEARN_DEFAULTS, then `extra`).

    Raises ValueError for an `extra` option the learner does not take."""
    learn = {**LEARN_DEFAULTS, **learn}
    fields = {"select": learn["select"].replace("_", "-"), "max_body": learn["max_body"],
              "conflict_limit": learn["conflict_limit"],
              "time_limit": float(learn["time_limit"]), "bias": learn["bias"]}
    if learn["fraction"] not in (None, 1, 1.0):
        fields.update(fraction=float(learn["fraction"]), seed=learn["seed"])
    extra = learn["extra"]
    if not isinstance(extra, list) or len(extra) % 2:
        raise ValueError("learn extra must be a list of option, value pairs, e.g. "
                         '["--penalty", "0"]')
    for flag, value in zip(map(str, extra[::2]), map(str, extra[1::2])):
        if flag not in EXTRA_LEARN_OPTIONS:
            raise ValueError(f"learn extra: unknown option {flag!r}; expected one of "
                             f"{', '.join(EXTRA_LEARN_OPTIONS)}")
        name, kind = EXTRA_LEARN_OPTIONS[flag]
        try:
            fields[name] = kind(value)
        except ValueError:
            raise ValueError(f"learn extra: {flag} takes a {kind.__name__}, "
                             f"got {value!r}") from None
    if fields.get("strategy", "usc") not in STRATEGIES:
        raise ValueError(f"learn extra: --strategy must be one of {', '.join(STRATEGIES)}")
    if fields.get("prove", "bounds") not in PROVE:
        raise ValueError(f"learn extra: --prove must be one of {', '.join(PROVE)}")
    return LearnOptions(**fields)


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
        options = domains.option_names(str(domain))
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
            path = find_file(spec, source)
            with open(path, "rb") as f:
                out[name] = RuleSet(name, path=spec, sha=rules_identity(f.read().decode()))
        elif isinstance(spec, dict) and "file" in spec:  # {file = "x.lp", const = {n = 4}}
            _only(spec, ("file", "const"), f"key in [rules.{name}]")
            consts = spec.get("const", {})
            if not isinstance(consts, dict) or not all(
                    isinstance(v, int) and not isinstance(v, bool) for v in consts.values()):
                raise ValueError(f"[rules.{name}] const must be a table of integers, e.g. "
                                 "const = {num_rocks = 4}")
            path = find_file(spec["file"], source)
            with open(path, "rb") as f:
                text = f.read().decode()
            pairs = tuple(sorted(consts.items()))
            out[name] = RuleSet(name, path=spec["file"], consts=pairs,
                                sha=rules_identity(text, pairs))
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


def find_file(path: str, source: str) -> str:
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
    for learn in [sweep.learn] + [r.recipe["learn"] for r in sweep.rules.values()
                                  if r.recipe]:
        if learn["select"] not in SELECTIONS:
            raise ValueError(f"unknown selection {learn['select']!r}; choose from "
                             f"{', '.join(SELECTIONS)}")
        learn_options(learn)
    ids = [c.id for c in cells]
    if len(set(ids)) != len(ids):
        raise ValueError("two grid points describe the same cell")


def _check_knowledge(knowledge: Any, rules: dict) -> None:
    """`knowledge` is basic, rules:NAME of a [rules] set, or policy:NAME: the policy network
    trained on the traces and example selection of the learned rule set NAME."""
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
