"""Running a sweep: the cells not yet in the results file, one row appended per cell.

`run` takes a cell runner, `runner(cell, context) -> metrics`: `evaluate_cell` for an
evaluate sweep, `learn_cell` for a learn sweep, a cheap fake in tests. Paired comparisons
come from `evaluate`: episode i with a given seed sees the same instance whatever the
planner config, so cells that differ only in knowledge are paired, and their per-episode
returns (JSON columns) give paired differences and CIs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import time
from collections.abc import Callable
from typing import Any

import domains
from pomcp_jax import distributed
from pomcp_jax.progress import Progress
from pomcp_jax.sweep.cache import learned_rules, rules_path, trace_file
from pomcp_jax.sweep.schema import EVALUATE_METRICS, PRIOR_KEYS, Cell, Sweep, learn_options
from pomcp_jax.sweep.store import (
    Results,
    append_line,
    atomic_write,
    check_compatible,
    format_line,
    locked,
    read_results,
    set_aside_superseded,
    superseded_path,
    workdir_of,
    write_header,
    write_meta,
)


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
    # In a multi-process run (pomcp_jax.distributed) process 0 owns the results file and
    # decides which cells run; every process plays every cell's share of the episodes.
    leader = distributed.is_leader()
    if leader and (moved := set_aside_superseded(out)):
        log(f"{out}: {moved} rows of rules learned by an older learner moved to "
            f"{superseded_path(out)}; their cells run again")
    with locked(out) if leader else contextlib.nullcontext():
        results = read_results(out, repair=True) if leader else Results(header=(), rows=())
        if results.repaired:
            log(f"{out}: dropped a partially written last line")
        if leader:
            check_compatible(out, results, sweep)
            if not results.header:
                write_header(out, sweep.columns)
            write_meta(sweep, out)
        cells = select(sweep, only)
        todo_ids = set(distributed.share([c.id for c in cells if c.id not in results.cells]))
        todo = [c for c in cells if c.id in todo_ids]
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
                if leader:
                    append_line(out, format_line(sweep.columns, row))
                bar.update(1)
    return Report(total=len(cells), skipped=len(cells) - len(todo), ran=len(todo), out=out,
                  repaired=results.repaired, seconds=time.perf_counter() - t0)


def domain_of(sweep: Sweep, settings: dict):
    return domains.make(sweep.domain, **{k: settings.get(k)
                                         for k in domains.option_names(sweep.domain)})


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
        path = rules_path(ruleset, context.sweep, context.workdir, context.workers)
        rules = RulePrior.from_file(path, domain.signature,
                                    domain.num_actions, s["rules_engine"],
                                    consts=dict(ruleset.consts), verify=context.verify)
    if knowledge == "policy":
        from pomcp_jax.neural import PolicyPrior

        path = rules_path(context.sweep.rules[s["rules"]], context.sweep, context.workdir,
                          context.workers, what="policy")
        policy = PolicyPrior.from_file(path, domain.name, domain.signature,
                                       domain.num_actions)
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


def learn_cell(cell: Cell, context: Context) -> dict:
    """A learn sweep's cell: learn from a fraction of the examples and compare with the rules
    learned from all of them (the paper's Fig. 4a/b)."""
    from pomcp_jax.evaluate import versions
    from pomcp_jax.learn.rule_file import learn_rule_file

    sweep, s = context.sweep, cell.settings
    options = {k: s.get(k) for k in domains.option_names(sweep.domain)
               if s.get(k) is not None}
    traces = trace_file(sweep.trace_recipe(s), context.workdir, context.workers)
    full = {**sweep.learn, "select": s["select"], "fraction": 1.0}
    reference = learned_rules({"traces": sweep.traces, "learn": full}, sweep.domain,
                              options, context.workdir, context.workers)
    base = os.path.join(context.workdir, "cells", cell.id)
    learn = {**sweep.learn, "select": s["select"], "fraction": s["fraction"],
             "seed": s["seed"]}
    t0 = time.perf_counter()
    learned = learn_rule_file(traces, base + ".lp", learn_options(learn),
                              domain_name=sweep.domain, reference=reference)
    seconds = time.perf_counter() - t0
    metrics = json.loads(json.dumps(learned.report, default=str))
    atomic_write(base + ".json", json.dumps(metrics, indent=2) + "\n")
    uncovered = metrics.get("uncovered_fraction")
    return {"examples": metrics.get("examples_raw"),
            "uncovered_pct": None if uncovered is None else 100.0 * uncovered,
            "distance": metrics.get("distance_normalized"),
            "learn_s": seconds, "metrics": metrics, "versions": versions()}
