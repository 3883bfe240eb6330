"""The POMDP domains, as pure JAX functions (see `pomcp_jax.domain.Domain`).

`make(name, **options)` builds a domain from command-line style options; `DOMAINS` lists the
domains with their options, for `pomcp-jax domains`.
"""

from __future__ import annotations

import importlib
from typing import Any

# name -> (module, class, {option: help})
DOMAINS: dict[str, tuple[str, str, dict[str, str]]] = {
    "rocksample": ("domains.rocksample", "RockSample", {
        "layout": "named layout: paper-12x4, paper-24x4, classic-7x8, classic-11x11",
        "size": "grid size N (random instances)",
        "rocks": "number of rocks M (random instances)",
        "half_efficiency": "sensor half-efficiency distance H (default 20; 5 in paper layouts)",
    }),
    "battery": ("domains.battery", "Battery", {
        "length": "path length L (default 35)",
        "guess_rounding": "guess(L,V) as floor(P(level >= L)) (cumulative, default) or as the "
                          "sum of the floored per-level percentages (per-level, the authors' "
                          "host program)",
    }),
    "tiger": ("domains.tiger", "Tiger", {}),
}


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
