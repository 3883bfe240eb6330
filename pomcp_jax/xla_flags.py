"""The XLA options this project sets, so that a whole search compiles into one function on CPU.

- **Whole loops.** XLA:CPU runs a while loop whose body touches more than a small number of
  bytes (1 kB by default) as a sequence of kernels launched one by one at every iteration;
  smaller loops are compiled into one function. The simulation loop of a search carries its
  tree, so by default each simulation costs some 40 kernel launches. Raising the threshold
  compiles a whole search, and a whole episode, into one function: the same results bit for
  bit, about 1.6x more simulations per second and shorter compiles (docs/performance.md).
- **No library reductions.** From jaxlib 0.8.1 XLA:CPU hands a multiply-and-sum above a few
  thousand elements to a library (a YNNPACK "reduce" fusion). That is a call out of the
  compiled loop, which then runs kernel by kernel again: a policy network's layer over
  Battery's 11 levels at width 24 (`neural.network._dense`) made a search 1.5x the cost of
  plain POMCP (more beside another job), and 1.1x with the library reduction off
  (docs/results.md, 5d).

The options are read when JAX starts its CPU backend, so `import pomcp_jax` adds them to
`XLA_FLAGS` (which worker processes inherit). An option whose flag the user's `XLA_FLAGS`
already passes is left as the user set it.
"""

from __future__ import annotations

import importlib.metadata
import os
import re
import warnings
from collections.abc import MutableMapping

WHOLE_LOOPS = "xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=1000000000"
NO_LIBRARY_REDUCE = "xla_cpu_experimental_ynn_fusion_type=-reduce"
# an XLA that does not know a flag in XLA_FLAGS aborts the process, so the second option is
# only passed to the jaxlib releases that have it
_FIRST_JAXLIB = {NO_LIBRARY_REDUCE: (0, 8, 1)}


def options(jaxlib_version: str | None = None) -> tuple[str, ...]:
    """The options for `jaxlib_version` (default: the installed jaxlib's)."""
    if jaxlib_version is None:
        try:
            jaxlib_version = importlib.metadata.version("jaxlib")
        except importlib.metadata.PackageNotFoundError:
            jaxlib_version = "0"
    release = tuple(int(n) for n in re.findall(r"\d+", jaxlib_version)[:3])
    return tuple(o for o in (WHOLE_LOOPS, NO_LIBRARY_REDUCE)
                 if release >= _FIRST_JAXLIB.get(o, ()))


def set_options(environ: MutableMapping[str, str] = os.environ,
                jaxlib_version: str | None = None) -> tuple[str, ...]:
    """Appends each of `options()` as `--OPTION` to `environ["XLA_FLAGS"]` unless the user's
    flags already pass its flag; returns those appended. Warns if JAX's backend is already
    up (then they no longer take effect in this process)."""
    flags = environ.get("XLA_FLAGS", "")
    added = tuple(o for o in options(jaxlib_version)
                  if f"--{o.split('=', 1)[0]}" not in flags)
    if not added:
        return added
    environ["XLA_FLAGS"] = " ".join([flags, *(f"--{o}" for o in added)]).strip()
    if _backend_started():
        start = " ".join(f"--{o}" for o in added)
        warnings.warn("pomcp_jax was imported after JAX started its backend, so its loops "
                      "run as per-iteration kernels (about 1.6x slower on CPU); import "
                      f"pomcp_jax first, or start Python with XLA_FLAGS='{start}'",
                      stacklevel=3)
    return added


def _backend_started() -> bool:
    try:
        from jax._src import xla_bridge
        return xla_bridge.backends_are_initialized()
    except (ImportError, AttributeError):  # a JAX without this private helper: no warning
        return False
