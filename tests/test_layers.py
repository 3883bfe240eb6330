"""The library does not depend on its command line: no module below it imports it."""

from __future__ import annotations

import ast
import os

import pomcp_jax

PACKAGE = os.path.dirname(pomcp_jax.__file__)
CLI = ("pomcp_jax.cli", "pomcp_jax.commands")


def _imports(path: str) -> set[str]:
    with open(path) as f:
        tree = ast.parse(f.read(), path)
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def test_no_library_module_imports_the_command_line():
    offenders = []
    for root, _, files in os.walk(PACKAGE):
        relative = os.path.relpath(root, PACKAGE)
        if relative.split(os.sep)[0] == "commands":
            continue
        for name in files:
            if not name.endswith(".py") or (relative == "." and name == "cli.py"):
                continue
            path = os.path.join(root, name)
            bad = {m for m in _imports(path) if m.startswith(CLI)}
            offenders += [f"{os.path.relpath(path, PACKAGE)}: {m}" for m in sorted(bad)]
    assert offenders == []


def test_no_module_is_longer_than_500_lines():
    long = []
    for root, _, files in os.walk(PACKAGE):
        for name in files:
            if name.endswith(".py"):
                with open(os.path.join(root, name)) as f:
                    lines = sum(1 for _ in f)
                if lines > 500:
                    long.append(f"{name}: {lines}")
    assert long == []
