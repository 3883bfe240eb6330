"""Coverage of every candidate rule on every example, in bulk, as packed bits.

A single rule r derives, in the context of example e, the groundings `D_r(e) = {g : every
condition of r holds at (context(e), g)}` (0-ary heads: the variable is existential, so the
head holds iff D_r(e) is non-empty). A hypothesis H (a set of normal rules with this head)
derives the union of its rules' groundings, so, with the paper's examples (exc = G - inc):

* `pos[r, e]`: r derives the inc atom of positive example e;
* `bad[r, e]`: r derives an excluded atom of e;
* e is covered by H iff (e is a counterexample or some r in H has pos[r, e]) and no r in H
  has bad[r, e]  (exactly clingo's brave coverage of a stratified program: its one answer
  set; `tests/test_learn_coverage.py` checks this against clingo).

Conditions are evaluated once per (example, lane) with numpy and packed into uint64 words
over examples; a rule is then the AND of its conditions' words in each lane: lane 0 holds
the inc grounding of positive examples (grounding 0 of counterexamples), lanes 1..n-1 the
other groundings. Rules of a 0-ary head OR all lanes.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pomcp_jax.learn.examples import ExampleSet, Task
from pomcp_jax.learn.space import Condition, Space


@dataclasses.dataclass(frozen=True)
class Coverage:
    """pos, bad: uint64[R, W] bits over the task's examples (W = ceil(E / 64))."""

    pos: np.ndarray
    bad: np.ndarray
    num_examples: int

    def unpack(self, which: str = "pos") -> np.ndarray:
        """bool[R, E] (for tests and reports)."""
        words = getattr(self, which)
        bits = np.unpackbits(words.view(np.uint8), axis=1, bitorder="little")
        return bits[:, : self.num_examples].astype(bool)


def condition_table(c: Condition, contexts: dict[str, np.ndarray], n: int) -> np.ndarray:
    """bool[U, n]: the condition at each (context, grounding of the variable)."""
    u = next(iter(contexts.values())).shape[0]
    if c.op.startswith("index"):
        idx = np.arange(n)
        row = idx >= c.value if c.op == "index>=" else idx <= c.value
        return np.broadcast_to(row[None, :], (u, n))
    x = np.asarray(contexts[c.feature])
    if x.ndim == 1:
        x = x[:, None]
    if c.op == "bool":
        t = x.astype(bool)
    elif c.op == "not":
        t = ~x.astype(bool)
    elif c.op == ">=":
        t = x >= c.value
    elif c.op == "<=":
        t = x <= c.value
    else:
        t = (x >= c.value) & (x <= c.high)
    return np.broadcast_to(t, (u, n))


def pack(bits: np.ndarray) -> np.ndarray:
    """bool[..., E] -> uint64[..., ceil(E/64)] (little-endian bit order)."""
    e = bits.shape[-1]
    w = -(-e // 64)
    padded = np.zeros(bits.shape[:-1] + (w * 64,), bool)
    padded[..., :e] = bits
    return np.packbits(padded, axis=-1, bitorder="little").view(np.uint64)


def lanes(task: Task, n: int) -> np.ndarray:
    """int32[E, n]: the grounding of each lane of each example (see module docstring)."""
    e = len(task.inc)
    if task.entity is None:
        return np.broadcast_to(np.arange(n, dtype=np.int32), (e, n))
    inc = np.maximum(task.inc, 0)
    others = np.array([[i] + [g for g in range(n) if g != i] for i in range(n)], np.int32)
    return others[inc]


def condition_words(space: Space, task: Task, examples: ExampleSet, n: int) -> np.ndarray:
    """uint64[K + 1, n, W]: each condition per lane, plus an all-true row (index K)."""
    lane = lanes(task, n)  # [E, n]
    out = []
    for c in space.conditions:
        t = condition_table(c, examples.contexts, n)  # [U, n]
        out.append(pack(t[task.context[:, None], lane].T))  # [n, W]
    out.append(pack(np.ones((n, len(task.inc)), bool)))
    return np.stack(out)


def coverage(space: Space, task: Task, examples: ExampleSet, n: int,
             chunk: int = 512) -> Coverage:
    """pos/bad bits of every rule of `space` on every example of `task`. Rules go in chunks
    small enough for the cache ([chunk, n, W] words), written straight into the output."""
    words = condition_words(space, task, examples, n)
    k = len(space.conditions)
    body = np.where(space.body < 0, k, space.body)
    positive = pack(task.inc >= 0)
    negative = ~positive & pack(np.ones(len(task.inc), bool))
    pos = np.empty((len(body), words.shape[2]), np.uint64)
    bad = np.empty_like(pos)
    for start in range(0, len(body), chunk):
        idx = body[start:start + chunk]
        end = start + len(idx)
        d = np.take(words, idx[:, 0], axis=0)  # [C, n, W]
        for j in range(1, idx.shape[1]):
            d &= np.take(words, idx[:, j], axis=0)
        if task.entity is None or not space.with_var:
            derived = np.bitwise_or.reduce(d, axis=1)
            np.bitwise_and(derived, positive, out=pos[start:end])
            np.bitwise_and(derived, negative, out=bad[start:end])
        else:
            rest = np.bitwise_or.reduce(d[:, 1:], axis=1) if n > 1 else np.zeros_like(d[:, 0])
            np.bitwise_and(d[:, 0], positive, out=pos[start:end])
            np.bitwise_or(rest, d[:, 0] & negative, out=bad[start:end])
    return Coverage(pos, bad, len(task.inc))


def popcount_weight(words: np.ndarray, weight_bits: list[tuple[int, np.ndarray]],
                    chunk: int = 2048) -> np.ndarray:
    """Weighted popcount of each row of `words` [R, W]: sum over bit-planes of the weights.
    Rows go in chunks through one buffer: R x W temporaries per plane would cost more in
    page faults than in arithmetic on large example sets."""
    total = np.zeros(words.shape[0], np.int64)
    buf = np.empty((min(chunk, words.shape[0]), words.shape[1]), np.uint64)
    for start in range(0, words.shape[0], chunk):
        block = words[start:start + chunk]
        b = buf[: len(block)]
        for scale, plane in weight_bits:
            np.bitwise_and(block, plane, out=b)
            total[start:start + chunk] += scale * np.bitwise_count(b).sum(1, dtype=np.int64)
    return total


def weight_planes(weight: np.ndarray) -> list[tuple[int, np.ndarray]]:
    """The example weights as bit-planes, for `popcount_weight`."""
    planes, b = [], 0
    weight = np.asarray(weight, np.int64)
    while (weight >> b).any():
        planes.append((1 << b, pack(((weight >> b) & 1).astype(bool))))
        b += 1
    return planes


def row_keys(words: np.ndarray, block: int = 4096) -> np.ndarray:
    """uint64[R]: a hash of each row of `words` [R, W]: each word mixed (splitmix64's
    finalizer), then summed with random odd multipliers, wrapping. Without the mixing a
    product mod 2^64 only carries bits upwards: rows that differ in the top bit of two
    words, common in bitsets, would always collide. Only a grouping hint:
    `reduce.merge_identical` and `reduce.merge_examples` check every group against its
    first. Rows go in blocks (R x W temporaries would cost more in page faults)."""
    mult = np.random.default_rng(0x5EED).integers(1, 2**63, words.shape[1], np.uint64) | 1
    out = np.empty(words.shape[0], np.uint64)
    with np.errstate(over="ignore"):
        for start in range(0, words.shape[0], block):
            z = words[start:start + block] ^ (words[start:start + block] >> np.uint64(30))
            z *= np.uint64(0xBF58476D1CE4E5B9)
            z ^= z >> np.uint64(27)
            z *= np.uint64(0x94D049BB133111EB)
            z ^= z >> np.uint64(31)
            z *= mult[None, :]
            out[start:start + block] = z.sum(1, dtype=np.uint64)
    return out
