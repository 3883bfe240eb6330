"""The POMDP domains, as pure JAX functions (see `pomcp_jax.domain.Domain`).

`make(name, **options)` builds a domain from command-line style options. `name` is a
registered domain (`DOMAINS`, listed by `pomcp-jax domains`) or a user's own as
`package.module:factory`, where `factory(**options)` returns the domain: that is how a domain
written outside the project plugs into the CLI (`--domain`) and sweep configs (`[domain]
name`) without editing it (docs/new_domain.md). `spec(name)` is the one place where a name
becomes a factory and its options.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
import os
import sys
from collections.abc import Callable
from typing import Any


@dataclasses.dataclass(frozen=True)
class Option:
    """One option of a domain: its help text, its type (None: as given) and, if closed,
    its choices."""

    help: str
    type: Callable[[Any], Any] | None = int
    choices: tuple[str, ...] | None = None


# name -> (module, class, {option: Option}): the registered domains and their options, read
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

# What `make` checks a factory's result for: the planner reads these (pomcp_jax.domain).
_REQUIRED = ("name", "num_actions", "num_observations", "discount", "reward_range",
             "max_steps", "action_names", "signature", "sample_instance", "sample_state",
             "initial_belief", "initial_summary", "step", "obs_likelihood", "legal_actions",
             "preferred_actions", "update_summary", "summary_from_particles",
             "sample_from_summary", "features")


@dataclasses.dataclass(frozen=True)
class DomainSpec:
    """How a domain name is built.

    Attributes:
      name: the name as given (`rocksample`, or `package.module:factory`).
      factory: `factory(**options) -> Domain`; None values are left out before the call.
      options: option name -> Option, the keyword options the factory takes.
    """

    name: str
    factory: Callable[..., Any]
    options: dict[str, Option]


def spec(name: str) -> DomainSpec:
    """The factory and options of a registered domain or of `package.module:factory`.

    A plugin's module is imported from `sys.path`; when it is not found there, the working
    directory is added (as `python -m` has it), so `examples.corridor:make` works from the
    repository root without installing anything. Its options are the factory's keyword
    parameters. Raises a one-line ValueError for an unknown name, module or attribute.
    """
    if name in DOMAINS:
        module, cls, options = DOMAINS[name]
        return DomainSpec(name, getattr(importlib.import_module(module), cls).from_options,
                          options)
    module_name, colon, attribute = name.partition(":")
    if not colon:
        raise ValueError(f"unknown domain {name!r}; choose from {', '.join(DOMAINS)} or give "
                         "your own as package.module:factory")
    if not module_name or not attribute:
        raise ValueError(f"domain {name!r}: expected package.module:factory")
    module = _import(module_name, name)
    if not hasattr(module, attribute):
        raise ValueError(f"domain {name!r}: module {module_name!r} has no attribute "
                         f"{attribute!r}")
    factory = getattr(module, attribute)
    try:
        parameters = inspect.signature(factory).parameters.values()
    except TypeError:
        raise ValueError(f"domain {name!r}: {attribute!r} is not callable") from None
    except ValueError:  # a callable without a signature (some builtins): no options
        parameters = ()
    keyword = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    options = {p.name: Option("" if p.default is inspect.Parameter.empty
                              else f"default {p.default!r}", type=None)
               for p in parameters if p.kind in keyword}
    return DomainSpec(name, factory, options)


def option_names(name: str) -> tuple[str, ...]:
    """The option names of domain `name` (registered or `package.module:factory`), in
    order."""
    return tuple(spec(name).options)


def _import(module_name: str, name: str):
    """`module_name` imported, with the working directory on `sys.path` if its top-level
    package is not found elsewhere (spawned worker processes inherit `sys.path`)."""
    top = module_name.partition(".")[0]
    if importlib.util.find_spec(top) is None and os.getcwd() not in sys.path:
        sys.path.append(os.getcwd())
    try:
        return importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        missing = error.name or ""
        if module_name == missing or module_name.startswith(missing + "."):
            raise ValueError(f"domain {name!r}: no module named {missing!r} (on sys.path "
                             f"or in {os.getcwd()})") from None
        raise ValueError(f"domain {name!r}: importing {module_name!r} failed: {error}"
                         ) from None


def make(name: str, **options: Any):
    """The domain `name` built from `options` (None values mean "default").

    Raises ValueError for an unknown domain, an unknown option, impossible parameters, or a
    factory whose result lacks part of the `pomcp_jax.domain.Domain` interface or is not
    hashable (the planner's `jit` takes the domain as a static argument).
    """
    found = spec(name)
    options = {k: v for k, v in options.items() if v is not None}
    unknown = sorted(set(options) - set(found.options))
    if unknown:
        raise ValueError(f"domain {name!r} takes no option {', '.join(unknown)}")
    try:  # a factory that cannot take these options is the user's error, not a bug
        inspect.signature(found.factory).bind(**options)
    except TypeError as error:
        raise ValueError(f"domain {name!r}: {error}") from None
    except ValueError:
        pass
    domain = found.factory(**options)
    missing = [a for a in _REQUIRED if not hasattr(domain, a)]
    if missing:
        raise ValueError(f"domain {name!r}: the factory returned {type(domain).__name__}, "
                         f"which lacks {', '.join(missing)} (see pomcp_jax.domain.Domain)")
    try:
        hash(domain)
    except TypeError:
        raise ValueError(f"domain {name!r}: {type(domain).__name__} is not hashable; make it "
                         "a frozen dataclass") from None
    return domain
