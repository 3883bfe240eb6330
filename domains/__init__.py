"""The POMDP domains, as pure JAX functions (see `pomcp_jax.domain.Domain`).

`make(name, **options)` builds a domain from command-line style options; `DOMAINS` lists the
domains with their options, for the command line, the sweep configs and `pomcp-jax domains`.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any


@dataclasses.dataclass(frozen=True)
class Option:
    """One option of a domain: its help text, its type and, if closed, its choices."""

    help: str
    type: type = int
    choices: tuple[str, ...] | None = None


# name -> (module, class, {option: Option}): the one list of domains and their options, read
# by `make`, the command line (`--size`, ...) and the sweep configs' [domain] tables.
DOMAINS: dict[str, tuple[str, str, dict[str, Option]]] = {
    "rocksample": ("domains.rocksample", "RockSample", {
        "layout": Option("named layout: paper-12x4, paper-24x4, classic-7x8, classic-11x11",
                         str),
        "size": Option("grid size N (random instances)"),
        "rocks": Option("number of rocks M (random instances)"),
        "half_efficiency": Option("sensor half-efficiency distance H (default 20; 5 in "
                                  "paper layouts)", float),
    }),
    "battery": ("domains.battery", "Battery", {
        "length": Option("path length L (default 35)"),
        "guess_rounding": Option("guess(L,V) as floor(P(level >= L)) (cumulative, default) "
                                 "or as the sum of the floored per-level percentages "
                                 "(per-level, the authors' host program)", str,
                                 ("cumulative", "per-level")),
    }),
    "tiger": ("domains.tiger", "Tiger", {}),
}


def option_names(name: str) -> tuple[str, ...]:
    """The option names of domain `name`, in order."""
    return tuple(DOMAINS[name][2])


def make(name: str, **options: Any):
    """The domain `name` built from `options` (None values mean "default").

    Raises ValueError for an unknown domain, an unknown option or impossible parameters.
    """
    if name not in DOMAINS:
        raise ValueError(f"unknown domain {name!r}; choose from {', '.join(DOMAINS)}")
    module, cls, known = DOMAINS[name]
    options = {k: v for k, v in options.items() if v is not None}
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise ValueError(f"domain {name!r} takes no option {', '.join(unknown)}")
    return getattr(importlib.import_module(module), cls).from_options(**options)
