"""The files the project ships beside the package (`rules/*.lp`, `rules/*.bias`).

Commands and configs name them as `rules/...`, relative to the project root; `find`
resolves such a path from any working directory (of a source checkout or an editable
install: a wheel does not carry `rules/`).
"""

from __future__ import annotations

import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def find(path: str) -> str:
    """`path` if it exists (relative to the working directory), else under the project root.

    Returns `path` unchanged when neither exists, so the caller's "not found" error names the
    path the user gave.
    """
    if os.path.exists(path) or os.path.isabs(path):
        return path
    beside_package = os.path.join(ROOT, path)
    return beside_package if os.path.exists(beside_package) else path



def stamp(path: str) -> tuple[int, int] | None:
    """(mtime in ns, size) of the file `find(path)`: part of a loader's memo key, so that a
    file rewritten in a notebook session is read again instead of served from the memo.
    None when it cannot be read (the loader then reports the error)."""
    try:
        info = os.stat(find(path))
    except OSError:
        return None
    return info.st_mtime_ns, info.st_size
