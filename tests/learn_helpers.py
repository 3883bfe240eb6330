"""Synthetic examples for the learner's tests: random RockSample(7, 4) contexts (values
skewed towards the rules' thresholds so that every planted rule fires often), a target label,
and examples labelled by clingo's answer set of a planted program (independent of the
learner's own coverage code)."""

from __future__ import annotations

import clingo
import numpy as np

import domains
from pomcp_jax.asp import context_facts
from pomcp_jax.learn import coverage as C
from pomcp_jax.learn.examples import ExampleSet, Task
from pomcp_jax.learn.space import build_space, rule_text


def signature():
    return domains.make("rocksample", size=7, rocks=4).signature


def contexts(n: int, seed: int) -> dict[str, np.ndarray]:
    """[n, M] RockSample feature arrays plus a one-hot `target` (a random rock)."""
    rng = np.random.default_rng(seed)
    m = 4
    out = {
        "guess": rng.integers(0, 11, (n, m)) * 10,
        "dist": rng.integers(0, 5, (n, m)),
        "delta_x": rng.integers(-3, 4, (n, m)),
        "delta_y": rng.integers(-3, 4, (n, m)),
        "sampled": rng.random((n, m)) < 0.3,
        "num_sampled": rng.integers(0, 5, n) * 25,
    }
    for name in ("min_dist", "max_dist", "best_guess", "worst_guess"):
        out[name] = rng.random((n, m)) < 0.3
    out["target"] = np.eye(m, dtype=bool)[rng.integers(0, m, n)]
    return out


def facts(ctx: dict[str, np.ndarray], row: int, sig, without: str | None = None) -> str:
    one = {k: v[row] for k, v in ctx.items()}
    out = context_facts(one, sig)
    if without != "target":
        out += "".join(f" target({g})." for g in np.flatnonzero(one["target"]))
    return out


def answer_set(program: str, facts_text: str) -> set[str]:
    """The atoms of the one answer set of a stratified program, as strings."""
    ctl = clingo.Control(["--warn=none"])
    ctl.add("base", [], program + "\n" + facts_text)
    ctl.ground([("base", [])])
    atoms: set[str] = set()
    ctl.solve(on_model=lambda m: atoms.update(str(s) for s in m.symbols(atoms=True)))
    return atoms


def planted_examples(program: str, heads: dict[str, bool], n: int, seed: int,
                     flip: float = 0.0) -> tuple[ExampleSet, dict[str, np.ndarray]]:
    """One example per context and head, labelled by `program`: the derived grounding is the
    inc atom, nothing derived gives a counterexample (heads over R must derive at most one
    grounding). `flip` of the examples of each head get a wrong label (positive ->
    counterexample, counterexample -> a random grounding). Returns the examples and, per
    head, bool[n]: which examples were flipped."""
    sig = signature()
    ctx = contexts(n, seed)
    rng = np.random.default_rng(seed + 1)
    derived = [answer_set(program, facts(ctx, u, sig)) for u in range(n)]
    tasks, flipped = {}, {}
    for head, with_var in heads.items():
        size = 4 if with_var else 1
        inc = np.full(n, -1, np.int32)
        for u, atoms in enumerate(derived):
            hit = [g for g in range(size) if (f"{head}({g})" if with_var else head) in atoms]
            assert len(hit) <= 1, f"{head} derives {len(hit)} groundings"
            inc[u] = hit[0] if hit else -1
        f = np.zeros(n, bool)
        f[rng.choice(n, round(flip * n), replace=False)] = True
        wrong = np.where(inc >= 0, -1, rng.integers(0, size, n)).astype(np.int32)
        inc = np.where(f, wrong, inc).astype(np.int32)
        tasks[head] = Task(head, "rock" if with_var else None, size,
                           np.arange(n, dtype=np.int32), inc, np.ones(n, np.int64), n)
        flipped[head] = f
    return ExampleSet(ctx, tasks, {}, {"contexts": n}), flipped


def missed(examples: ExampleSet, bias, head: str, with_var: bool, result) -> np.ndarray:
    """bool[E]: the examples of `head` that the learned rules of `result` do not cover,
    by the learner's own coverage (the rules are found in the space by their text)."""
    task = examples.tasks[head]
    space = build_space(bias, head, with_var)
    cov = C.coverage(space, task, examples, 4)
    pos, bad = cov.unpack("pos"), cov.unpack("bad")
    texts = {r.text for r in result.rules}
    sig = signature()
    rows = [r for r in range(space.size) if rule_text(space, r, bias, sig) in texts]
    assert len(rows) == len(texts)
    return ~(np.where(task.inc >= 0, pos[rows].any(0), True) & ~bad[rows].any(0))
