"""Resumable parameter sweeps: a TOML config -> a grid of cells -> one CSV row per finished cell.

A sweep is the unit in which the paper's figures are reproduced. Its parts, one job each:

- `schema`: the config (TOML) validated into a `Sweep`, its grid of `Cell`s, their stable
  ids and the fingerprint of the fixed settings;
- `store`: the crash-safe results CSV (append one fsync'ed line per cell, cut a torn last
  line on restart, refuse rows of another configuration, one writer at a time, set aside
  the rows of an older learner);
- `cache`: the traces and learned rules a sweep needs, each made once and reused;
- `runner`: `run` and the cell runners `evaluate_cell` and `learn_cell`.

The library calls `evaluate`, the trace writer (`pomcp_jax.traces.record`) and the learner
(`pomcp_jax.learn.rule_file`) directly; `pomcp-jax sweep` is a thin layer over `run`.
"""

from pomcp_jax.sweep.cache import learned_rules, made, rules_path, trace_file
from pomcp_jax.sweep.identity import canonical, digest, rules_identity
from pomcp_jax.sweep.runner import (
    CellRunner,
    Context,
    Report,
    domain_of,
    evaluate_cell,
    learn_cell,
    parse_only,
    run,
    select,
)
from pomcp_jax.sweep.schema import (
    LEARN_DEFAULTS,
    PRIOR_KEYS,
    Cell,
    RuleSet,
    Sweep,
    from_dict,
    ignored_prior_settings,
    learn_options,
    load,
    normalized,
    trace_recipe,
)
from pomcp_jax.sweep.store import (
    Results,
    append_line,
    check_compatible,
    format_line,
    locked,
    parse_number,
    read_results,
    set_aside_superseded,
    superseded,
    superseded_path,
    workdir_of,
    write_meta,
)

__all__ = [
    "LEARN_DEFAULTS", "PRIOR_KEYS", "Cell", "CellRunner", "Context", "Report", "Results",
    "RuleSet", "Sweep", "append_line", "canonical", "check_compatible", "digest", "domain_of",
    "evaluate_cell", "format_line", "from_dict", "ignored_prior_settings", "learn_cell",
    "learn_options", "learned_rules", "load", "locked", "made", "normalized", "parse_number",
    "parse_only", "read_results", "rules_identity", "rules_path", "run", "select",
    "set_aside_superseded", "superseded", "superseded_path", "trace_file", "trace_recipe",
    "workdir_of", "write_meta",
]
