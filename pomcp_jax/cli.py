"""The `pomcp-jax` command line: one subcommand per module of `pomcp_jax.commands`.

Each command module defines `HELP` (one line), `add_arguments(parser)` and `main(args) -> int`;
the module's name, with hyphens for underscores, is the command's.
Errors a user can fix (bad options, bad files, impossible configs) are raised as `ValueError`
or `OSError` and printed as one line, exit status 2; anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from pomcp_jax import __version__, commands
from pomcp_jax.commands._common import check_args, start_processes


class _Parser(argparse.ArgumentParser):
    """argparse with its errors in one line, as every other user error (exit status 2)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="pomcp-jax",
        description="Batch POMCP in JAX with ASP rules learned from its own traces.",
    )
    parser.add_argument("--version", action="version", version=f"pomcp-jax {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    names = sorted(m.name for m in pkgutil.iter_modules(commands.__path__))
    for name in (n for n in names if not n.startswith("_")):
        module = importlib.import_module(f"{commands.__name__}.{name}")
        # argparse %-formats help strings, so a literal "95 %" must be escaped.
        cmd = sub.add_parser(name.replace("_", "-"), help=module.HELP.replace("%", "%%"),
                             description=module.HELP)
        module.add_arguments(cmd)
        cmd.set_defaults(run=module.main)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    try:
        check_args(args)
        if hasattr(args, "processes"):
            status = start_processes(args, argv)
            if status is not None:
                return status
        return int(args.run(args) or 0)
    except (ValueError, OSError) as error:
        print(f"pomcp-jax {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pomcp-jax {args.command}: interrupted", file=sys.stderr)
        return 130


def entry() -> int:
    """The `pomcp-jax` executable: `main` with JAX's persistent compilation cache on.

    Worker processes, sweep cells and repeated runs compile the same programs; from the cache
    a compile becomes a load. The cache is $JAX_COMPILATION_CACHE_DIR if set, else
    ~/.cache/pomcp-jax/xla; POMCP_JAX_NO_CACHE=1 compiles everything afresh. (`main`, which
    the tests call, leaves JAX's configuration alone.)
    """
    if os.environ.get("POMCP_JAX_NO_CACHE") != "1":
        import jax

        cache = os.environ.setdefault(  # the environment carries it to worker processes
            "JAX_COMPILATION_CACHE_DIR",
            os.path.join(os.path.expanduser("~"), ".cache", "pomcp-jax", "xla"))
        jax.config.update("jax_compilation_cache_dir", cache)
    return main()


if __name__ == "__main__":
    sys.exit(entry())
