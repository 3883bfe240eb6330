"""What ids are taken of: canonical JSON, its hash, and a rule file's program text.

A cell's id and a results file's fingerprint are hashes of canonical settings; a rule
file's identity is the hash of its program without comments and spacing, so annotating a
rule file keeps the cells measured with it.
"""

from __future__ import annotations

import hashlib
import json
import re
from typing import Any


def canonical(obj: Any) -> str:
    """JSON with sorted keys and no whitespace: the text a hash is taken of."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def digest(obj: Any) -> str:
    text = obj if isinstance(obj, str) else canonical(obj)
    return hashlib.sha256(text.encode()).hexdigest()


# What carries no meaning in ASP: comments (outside string literals) and spacing.
_ASP_SPACING = re.compile(r'("(?:\\.|[^"\\])*")|(?:\s|%\*.*?\*%|%[^\n]*)+', re.DOTALL)


def program_text(text: str) -> str:
    """A rule file's text without its comments, each run of space and comments one space:
    what its identity is taken of, so annotating a rule file keeps the cells measured
    with it."""
    return _ASP_SPACING.sub(lambda m: m.group(1) or " ", text).strip()


def rules_identity(text: str, consts: tuple[tuple[str, int], ...] = ()) -> str:
    """The identity of a rule file's program (`program_text`) with its -c constants."""
    program = program_text(text)
    return digest(program + canonical(dict(consts))) if consts else digest(program)
