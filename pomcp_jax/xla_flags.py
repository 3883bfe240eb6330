"""The one XLA option this project sets: whole while loops compiled as single kernels on CPU.

XLA:CPU runs a while loop whose body touches more than a small number of bytes (1 kB by
default) as a sequence of kernels launched one by one at every iteration; smaller loops
are compiled into one function. The simulation loop of a search carries its tree, so by
default each simulation costs some 40 kernel launches. Raising the threshold compiles a
whole search, and a whole episode, into one function: the same results bit for bit, about
1.6x more simulations per second and shorter compiles (docs/performance.md).

The option is read when JAX starts its CPU backend, so `import pomcp_jax` sets it in
`XLA_FLAGS` (which worker processes inherit) unless the user's `XLA_FLAGS` already passes
`xla_backend_extra_options`, which is then left as it is.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import MutableMapping

OPTION = "xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=1000000000"


def compile_whole_loops(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Adds `--OPTION` to `environ["XLA_FLAGS"]`; False if the user's flags already set
    `xla_backend_extra_options` (left unchanged). Warns if JAX's backend is already up."""
    flags = environ.get("XLA_FLAGS", "")
    if "xla_backend_extra_options" in flags:
        return False
    environ["XLA_FLAGS"] = f"{flags} --{OPTION}".strip()
    if _backend_started():
        warnings.warn("pomcp_jax was imported after JAX started its backend, so its loops "
                      "run as per-iteration kernels (about 1.6x slower on CPU); import "
                      f"pomcp_jax first, or start Python with XLA_FLAGS=--{OPTION}",
                      stacklevel=3)
    return True


def _backend_started() -> bool:
    try:
        from jax._src import xla_bridge
        return xla_bridge.backends_are_initialized()
    except (ImportError, AttributeError):  # a JAX without this private helper: no warning
        return False
