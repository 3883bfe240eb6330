"""Rule-file text before clingo sees it: reading, the checks clingo cannot make, `#include`.

clingo's parser is the reference, but three kinds of input go wrong inside it rather than
with a message: a byte sequence that is not UTF-8 (its logger cannot decode its own message
and aborts the process: `PANIC`), integer literals beyond 32 bits (they wrap silently, and
clingo wraps them the same way, so verification cannot see it) and `#include "x.lp"` in text
handed over as a string (resolved against the working directory, whereas clingo resolves it
against the including file). This module reads a file into text with every such case turned
into one `AspError` naming the file and the line, and rewrites relative includes to absolute
paths so that clingo, given the text, reads the files the author meant.
"""

from __future__ import annotations

import os
import re

from pomcp_jax import shipped

INT_MAX = 2**31 - 1  # clingo's integers are 32-bit and wrap silently


class AspError(ValueError):
    """A rule file outside the supported fragment: `file:line: what is wrong`."""


def read_file(path: str) -> tuple[str, str]:
    """`(resolved path, text)` of a rule file; every unreadable case is an `AspError`."""
    resolved = shipped.find(path)
    return resolved, _decode(resolved, path).removeprefix("\ufeff")


def _decode(resolved: str, path: str) -> str:
    if os.path.isdir(resolved):
        raise AspError(f"{path}: is a directory, not a rule file")
    try:
        with open(resolved, "rb") as handle:
            data = handle.read()
    except OSError as error:
        raise AspError(f"{path}: cannot read rule file: {error.strerror or error}") from None
    if b"\0" in data:
        raise AspError(f"{path}: is a binary file, not an ASP rule file (it contains NUL "
                       "bytes)")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as error:
        line = data[:error.start].count(b"\n") + 1
        raise AspError(f"{path}:{line}: not UTF-8 text (byte 0x{data[error.start]:02x}); "
                       "is this a rule file?") from None
    return text


_LONG_NUMBER = re.compile(r"\d{10}")
_TOKEN = re.compile(r'%\*.*?\*%|%[^\n]*|"(?:[^"\\\n]|\\.)*"|#include\b'
                    r"|_*[A-Za-z][A-Za-z0-9_']*|\d+|.", re.DOTALL)


def _check_included(path: str, seen: set[str]) -> None:
    """An included file is read by clingo itself: refuse what would abort it (a BOM, bytes
    that are not UTF-8, non-ASCII code) or wrap silently, naming that file; then its own
    includes, against its folder."""
    real = os.path.realpath(path)
    if real in seen:
        return
    seen.add(real)
    text = _decode(path, path)
    if text.startswith("\ufeff"):
        raise AspError(f"{path}: starts with a UTF-8 byte order mark, which clingo cannot "
                       "read in an included file; remove it")
    prepare(text, path, os.path.dirname(path) or ".", seen)


def prepare(text: str, file: str, base_dir: str | None, seen: set[str] | None = None) -> str:
    """Checked text for clingo: refuses non-ASCII code and 32-bit overflow, fixes includes.

    Comments may hold any text; outside them every character must be ASCII (clingo's
    messages quote the code, and a message it cannot decode aborts the process). Relative
    `#include "x.lp"` paths are made absolute against `base_dir` (the including file's
    folder), which keeps every line where it was.
    """
    text = text.removeprefix("\ufeff")
    if text.isascii() and "#include" not in text and not _LONG_NUMBER.search(text):
        return text  # nothing to check or rewrite (the common case, and fast for big files)
    out: list[str] = []
    line = 1
    include = False
    for match in _TOKEN.finditer(text):
        token = match.group()
        comment = token.startswith("%")
        if not comment and not token.isascii():
            bad = next(c for c in token if not c.isascii())
            raise AspError(f"{file}:{line}: non-ASCII character {bad!r} (U+{ord(bad):04X}) "
                           "outside a comment; ASP code is ASCII")
        if token.isdigit() and int(token) > INT_MAX:
            raise AspError(f"{file}:{line}: integer {token} is beyond clingo's 32-bit range "
                           f"(at most {INT_MAX}; clingo would wrap it silently)")
        if include and token.startswith('"'):
            target = token[1:-1]
            if base_dir is not None and not os.path.isabs(target):
                target = os.path.join(os.path.abspath(base_dir), target)
            if not os.path.isfile(target):
                raise AspError(f"{file}:{line}: #include {token}: file not found ({target})")
            _check_included(target, set() if seen is None else seen)
            token = '"' + target.replace("\\", "\\\\") + '"'
        if not token.isspace() and not comment:
            include = token == "#include"
        out.append(token)
        line += token.count("\n")
    return "".join(out)


def check_int(value: int, file_line: str, what: str) -> int:
    """`value` if clingo's 32-bit integers hold it, else an `AspError` (no silent wrap)."""
    if not -INT_MAX - 1 <= value <= INT_MAX:
        raise AspError(f"{file_line}: {what} = {value} is beyond clingo's 32-bit range "
                       "(clingo would wrap it silently)")
    return value
