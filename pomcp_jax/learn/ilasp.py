"""ILASP tasks from the learner's examples, and reading their examples back.

`export_tasks` writes one file per head, `DIR/HEAD.las`: the examples in ILASP syntax
(`examples.to_ilasp`: `#pos(id@weight, {inc}, {exc}, {context}).` and brave orderings)
after a comment that names the bias. `read_examples` parses the `#pos` examples back, so
that a test can check each against a hypothesis with clingo (inc in the answer set, exc
out of it) and compare with the learner's own coverage.
"""

from __future__ import annotations

import dataclasses
import os
import re

from pomcp_jax.learn.examples import ExampleSet, to_ilasp

POS = re.compile(r"#pos\((\w+)(?:@(\d+))?, \{([^}]*)\}, \{([^}]*)\}, \{([^}]*)\}\)\.")


@dataclasses.dataclass(frozen=True)
class IlaspExample:
    """One `#pos` example: id, weight (penalty), inc and exc atoms, context facts."""

    name: str
    weight: int
    inc: tuple[str, ...]
    exc: tuple[str, ...]
    context: str


def export_tasks(examples: ExampleSet, bias, signature, directory: str) -> list[str]:
    """Writes DIR/HEAD.las for every head of `bias` with examples; returns the paths."""
    os.makedirs(directory, exist_ok=True)
    paths = []
    for head, _ in bias.heads:
        task = examples.tasks.get(head)
        if task is None or not len(task.weight):
            continue
        path = os.path.join(directory, f"{head}.las")
        with open(path, "w") as f:
            f.write(f"% ILASP examples of `{head}` (bias {bias.source}; "
                    f"{len(task.weight)} merged examples, {int(task.weight.sum())} raw)\n")
            f.write(to_ilasp(examples, head, signature))
        paths.append(path)
    return paths


def _atoms(text: str) -> tuple[str, ...]:
    return tuple(a.strip() for a in re.split(r",\s*(?![^()]*\))", text) if a.strip())


def read_examples(text: str) -> list[IlaspExample]:
    """The `#pos` examples of an exported task (ordering alternatives included)."""
    return [IlaspExample(m[1], int(m[2] or 1), _atoms(m[3]), _atoms(m[4]), m[5].strip())
            for m in POS.finditer(text)]
