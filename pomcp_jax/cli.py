"""The `pomcp-jax` command line: one subcommand per module of `pomcp_jax.commands`.

Each command module defines `HELP` (one line), `add_arguments(parser)` and `main(args) -> int`.
Errors a user can fix (bad options, bad files, impossible configs) are raised as `ValueError`
or `OSError` and printed as one line, exit status 2; anything else is a bug and keeps its
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from pomcp_jax import commands


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pomcp-jax",
        description="Batch POMCP in JAX with ASP rules learned from its own traces.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    names = sorted(m.name for m in pkgutil.iter_modules(commands.__path__))
    for name in (n for n in names if not n.startswith("_")):
        module = importlib.import_module(f"{commands.__name__}.{name}")
        # argparse %-formats help strings, so a literal "95 %" must be escaped.
        cmd = sub.add_parser(name, help=module.HELP.replace("%", "%%"), description=module.HELP)
        module.add_arguments(cmd)
        cmd.set_defaults(run=module.main)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except (ValueError, OSError) as error:
        print(f"pomcp-jax {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pomcp-jax {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
