"""Exact reductions of one head's selection problem, on bitsets, before any search.

The problem (ILASP's objective with penalty P): choose a set H of candidate rules minimising

    f(H) = sum of len(r), r in H  +  P * (weight of the examples H does not cover)

where a positive example is covered iff some rule of H derives its inc atom and no rule of
H violates it (derives an excluded atom), and a counterexample iff no rule violates it.
With good[r] = the positive examples r derives without violating them and bad[r] = the
examples r violates, f(H) = sum len + P * w(union bad) + P * w(Pos - union good - union bad):
only (good, bad, len) of a rule matter.

Every reduction below keeps the optimum value (each comment says why) and the optimum is
found among what is left; `tests/test_learn_reduce.py` checks this against brute force on
many random instances:

* unpaying: P * w(good[r]) <= len(r): dropping r from any H loses at most w(good[r]) of
  coverage and saves len(r), so an optimal H without r exists;
* identical: rules with the same (good, bad) keep the shortest;
* examples: examples with the same columns merge (weights add); a positive example no
  rule derives is a constant cost, a counterexample no rule violates a constant 0;
* conflicting pairs: a positive example e no rule violates and a counterexample n that
  exactly the rules deriving e violate: H covers e iff it violates n, so the pair costs
  P * min(w_e, w_n) plus the excess of the heavier one (same contexts, different actions:
  the traces' noise). `relax_conflicts` nets out the pairs where the rules deriving e are
  only a subset of those violating n: every H then costs at least as much in p as in the
  result, which is used for lower bounds only;
* bound: when a lower bound on f(H) over every H containing r (`bounds.member_bounds`,
  `bounds.relative_bounds`) is >= the cost F of a known hypothesis, no H containing r
  beats it;
* dominated: d dominates r when good[d] >= good[r], bad[d] <= bad[r], len(d) <= len(r)
  (ties broken by index): swapping r for d in any H is no worse.

Rows are bitsets over examples: uint64[R, W], W = ceil(E / 64) (coverage.pack's layout).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pomcp_jax.learn.coverage import pack, popcount_weight, row_keys, weight_planes


@dataclasses.dataclass(frozen=True)
class Problem:
    """One head's selection problem (R candidates, E examples, W = ceil(E / 64) words).

    Attributes:
      good: uint64[R, W] positive examples the rule derives and does not violate.
      bad: uint64[R, W] examples it violates (derives an excluded atom of).
      positive: bool[E]; weight: int64[E]; length: int64[R]; penalty: P (>= 1).
      ids: int64[R] the candidates' indices in the space they came from.
      constant: cost of examples already taken out (paid whatever H is).
    """

    good: np.ndarray
    bad: np.ndarray
    positive: np.ndarray
    weight: np.ndarray
    length: np.ndarray
    ids: np.ndarray
    penalty: int
    constant: int = 0

    @property
    def size(self) -> int:
        return int(self.length.shape[0])

    def take(self, rows: np.ndarray) -> Problem:
        """The problem restricted to candidates `rows` (indices or bool[R])."""
        return dataclasses.replace(self, good=self.good[rows], bad=self.bad[rows],
                                   length=self.length[rows], ids=self.ids[rows])

    def weighted(self, words: np.ndarray) -> np.ndarray:
        """int64[R]: the example weight of each row of `words` [R, W]."""
        return popcount_weight(words, weight_planes(self.weight))

    def lost(self, chosen) -> np.ndarray:
        """bool[E]: the examples H = candidate rows `chosen` does not cover."""
        chosen = list(chosen)
        e = len(self.weight)
        if not chosen:
            return self.positive.copy()
        good = unpack(np.bitwise_or.reduce(self.good[chosen], axis=0)[None], e)[0]
        bad = unpack(np.bitwise_or.reduce(self.bad[chosen], axis=0)[None], e)[0]
        return (self.positive & ~(good & ~bad)) | (~self.positive & bad)

    def cost(self, chosen) -> int:
        """f(H) for H = candidate rows `chosen` (the module docstring's objective)."""
        chosen = list(chosen)
        return (self.constant + int(self.length[chosen].sum())
                + self.penalty * int(self.weight[self.lost(chosen)].sum()))

    def unpacked(self) -> tuple[np.ndarray, np.ndarray]:
        """good, bad as bool[R, E] (for the clingo encoding and tests)."""
        return unpack(self.good, len(self.weight)), unpack(self.bad, len(self.weight))


def unpack(words: np.ndarray, e: int) -> np.ndarray:
    """uint64[R, W] -> bool[R, e] (coverage.pack's bit order)."""
    bits = np.unpackbits(words.view(np.uint8), axis=1, count=e, bitorder="little")
    return bits.view(bool)


def problem(pos: np.ndarray, bad: np.ndarray, positive: np.ndarray, weight: np.ndarray,
            length: np.ndarray, penalty: int, ids: np.ndarray | None = None) -> Problem:
    """A Problem from coverage words (pos, bad: uint64[R, W] as `coverage.Coverage`):
    good = pos & ~bad on positive examples (a rule's own violation kills its derivation)."""
    positive = np.asarray(positive, bool)
    good = np.bitwise_not(bad)  # in place from here: R x W temporaries are costly
    good &= pos
    good &= pack(positive)[None, :]
    ids = np.arange(len(length)) if ids is None else np.asarray(ids)
    return Problem(good, bad, positive, np.asarray(weight, np.int64),
                   np.asarray(length, np.int64), ids.astype(np.int64), int(penalty))


def from_bool(pos: np.ndarray, bad: np.ndarray, positive: np.ndarray, weight, length,
              penalty: int) -> Problem:
    """A Problem from bool[R, E] coverage (tests, small instances)."""
    return problem(pack(pos), pack(bad), positive, weight, length, penalty)


def transpose(words: np.ndarray, columns: int, block: int = 4096) -> np.ndarray:
    """uint64[R, W] bits over `columns` -> uint64[columns, ceil(R / 64)]: the same bit
    matrix with rows and columns swapped. Rows go in blocks (block x columns bools at a
    time); each byte of the result is assembled from 8 consecutive rows with shifts over
    contiguous memory (a strided bit-pack along rows is several times slower)."""
    rows = words.shape[0]
    out = np.zeros((-(-rows // 64) * 8, columns), np.uint8)  # [row bytes, columns]
    for start in range(0, rows, block):  # block is a multiple of 8: byte-aligned
        bits = unpack(words[start:start + block], columns)
        if len(bits) % 8:
            bits = np.concatenate([bits, np.zeros((-len(bits) % 8, columns), bool)])
        planes = bits.view(np.uint8).reshape(len(bits) // 8, 8, columns)
        byte = planes[:, 0].copy()
        for k in range(1, 8):
            byte |= planes[:, k] << k
        out[start // 8:start // 8 + len(byte)] = byte
    return np.ascontiguousarray(out.T).view(np.uint64)


def merge_examples(p: Problem, net_conflicts: bool = False) -> Problem:
    """The same problem on fewer examples: those with identical columns over p's candidates
    merged (weights add), a positive example no candidate derives moved into the constant,
    a counterexample no candidate violates and an example of weight 0 dropped; with
    `net_conflicts`, the conflicting pairs then netted out (`cancel_conflicts`). Every H
    costs the same in both.

    Columns are grouped by a hash of their bits (on the transposed matrices: no R x E
    bools at once) and every column of a group is checked against the group's first;
    should a hash ever collide, the exact column-wise unique is used instead."""
    e = len(p.weight)
    good, bad = transpose(p.good, e), transpose(p.bad, e)  # [E, ceil(R / 64)]
    with np.errstate(over="ignore"):
        key = (row_keys(good) * np.uint64(0x9E3779B97F4A7C15) + row_keys(bad)
               + p.positive.astype(np.uint64))
    order = np.lexsort((np.arange(e), key))
    first = np.r_[True, key[order][1:] != key[order][:-1]]
    group = np.cumsum(first) - 1  # group of order[i]
    rep = order[first]
    same = ((good[order] == good[rep[group]]).all(1) & (bad[order] == bad[rep[group]]).all(1)
            & (p.positive[order] == p.positive[rep[group]]))
    if not same.all():  # a collision: the exact path
        columns = np.concatenate([p.positive[:, None].astype(np.uint64), good, bad], axis=1)
        _, rep, inverse = np.unique(columns, axis=0, return_index=True, return_inverse=True)
        group = inverse.reshape(-1)[order]
    weight = np.bincount(group, weights=p.weight[order], minlength=len(rep)).astype(np.int64)
    good, bad, positive = good[rep], bad[rep], p.positive[rep]
    never_derived = positive & ~good.any(1)
    constant = p.constant + p.penalty * int(weight[never_derived].sum())
    if net_conflicts:
        paid = _net(weight, _conflicts(good, bad, positive, weight))
        constant += p.penalty * paid
    keep = ~never_derived & (positive | bad.any(1)) & (weight > 0)
    return dataclasses.replace(
        p, good=transpose(good[keep], p.size), bad=transpose(bad[keep], p.size),
        positive=positive[keep], weight=weight[keep], constant=constant)


def _conflicts(good: np.ndarray, bad: np.ndarray, positive: np.ndarray, weight: np.ndarray):
    """[(e, n, amount)]: the conflicting pairs of distinct columns (`cancel_conflicts`);
    good, bad: the bits transposed (uint64[E, ceil(R / 64)])."""
    free = np.flatnonzero(positive & good.any(1) & ~bad.any(1))  # derived, never violated
    by_column = {good[i].tobytes(): int(i) for i in free}
    pairs = []
    for n in np.flatnonzero(~positive):
        i = by_column.get(bad[n].tobytes())
        if i is not None:
            pairs.append((i, int(n), int(min(weight[i], weight[n]))))
    return pairs


def _net(weight: np.ndarray, pairs) -> int:
    """Takes each (positive, counterexample, amount) of `pairs` off both weights (in
    place); returns the amount paid whatever H is (times P: the constant's share)."""
    for e, n, amount in pairs:
        weight[e] -= amount
        weight[n] -= amount
    return sum(amount for _, _, amount in pairs)


def cancel_conflicts(p: Problem) -> Problem:
    """The same problem with every conflicting pair netted out: a positive example e that
    no candidate violates and a counterexample n violated by exactly the candidates that
    derive e. For every H, e is covered iff n is violated, so the pair costs
    P * min(w_e, w_n) whatever H is, plus the heavier one's excess as an example of its own
    kind (one that nets to 0 weighs nothing). Every H costs the same in both. Columns must
    be distinct (`merge_examples`), so each e has at most one such n."""
    e = len(p.weight)
    weight = p.weight.copy()
    paid = _net(weight, _conflicts(transpose(p.good, e), transpose(p.bad, e), p.positive,
                                   weight))
    return dataclasses.replace(p, weight=weight, constant=p.constant + p.penalty * paid)


def relax_conflicts(p: Problem, chunk: int = 32) -> Problem:
    """A problem that costs no more than p for any H (a relaxation, for lower bounds only):
    a positive example e and a counterexample n such that every candidate that derives e
    (good[:, e]) violates n: an H that covers e violates n, so the two cost at least
    P * min of their weights together. Pairs are matched greedily (the positives with the
    fewest partners first), each unit of weight in at most one pair, and netted out as in
    `cancel_conflicts` (examples that net to 0 stay, at weight 0). e's partners are the
    counterexamples in the AND of the bad rows of the candidates that derive it, taken
    `chunk` rows at a time, the rules that violate least first, until it is empty (for
    most positives after the first chunk)."""
    e = len(p.weight)
    negative = pack(~p.positive)
    # the rules that violate least first: the AND is then empty after a few of them
    q = p.take(np.argsort(np.bitwise_count(p.bad & negative).sum(1), kind="stable"))
    positives = np.flatnonzero(p.positive)
    derivers = unpack(transpose(q.good, e)[positives], q.size)  # [Q, R]
    partners = {}
    for i, rows in zip(positives.tolist(), derivers):
        words = negative
        rules = np.flatnonzero(rows)
        for start in range(0, len(rules), chunk):
            words = words & np.bitwise_and.reduce(q.bad[rules[start:start + chunk]], axis=0)
            if not words.any():
                break
        if words.any():
            partners[i] = np.flatnonzero(unpack(words[None], e)[0])
    weight = p.weight.copy()  # what is left to match
    paid = 0
    for i in sorted(partners, key=lambda i: len(partners[i])):
        for n in partners[i]:
            amount = int(min(weight[i], weight[n]))
            paid += _net(weight, [(i, int(n), amount)])
            if not weight[i]:
                break
    return dataclasses.replace(p, weight=weight, constant=p.constant + p.penalty * paid)


def drop_unpaying(p: Problem) -> Problem:
    """Candidates with P * w(good) > len only (see the module docstring)."""
    return p.take(p.penalty * p.weighted(p.good) > p.length)


def merge_identical(p: Problem) -> Problem:
    """One candidate (the shortest, then the first) per distinct (good, bad).

    Rows are grouped by a 64-bit hash of each (a sort of R keys, not a row-wise unique of
    R x 2W words) and every row of a group is checked against the group's first; should a
    hash ever collide, the exact row-wise unique is used instead."""
    if p.size < 2:
        return p
    with np.errstate(over="ignore"):
        key = row_keys(p.good) * np.uint64(0x9E3779B97F4A7C15) + row_keys(p.bad)
    order = np.lexsort((np.arange(p.size), p.length, key))
    sorted_key = key[order]
    first = np.r_[True, sorted_key[1:] != sorted_key[:-1]]
    rep = order[np.maximum.accumulate(np.where(first, np.arange(p.size), 0))]
    rows, reps = order[~first], rep[~first]
    if ((p.good[rows] == p.good[reps]).all() and (p.bad[rows] == p.bad[reps]).all()):
        return p.take(np.sort(order[first]))
    order = np.lexsort((np.arange(p.size), p.length))  # a collision: the exact path
    _, keep = np.unique(np.concatenate([p.good[order], p.bad[order]], axis=1), axis=0,
                        return_index=True)
    return p.take(np.sort(order[keep]))


def dominated(p: Problem, anchors: np.ndarray) -> np.ndarray:
    """bool[R]: candidates dominated by one of `anchors` (row indices), ties by index.

    Exact for every pair it checks; only dominators among the anchors are looked for (a
    full R x R check costs R^2 W): the caller passes the strongest candidates."""
    out = np.zeros(p.size, bool)
    rows = np.arange(p.size)
    for a in np.asarray(anchors):
        sub = ~np.any(p.good & ~p.good[a], axis=1)  # good[r] <= good[a]
        sub &= ~np.any(p.bad[a] & ~p.bad, axis=1)  # bad[a] <= bad[r]
        sub &= p.length[a] <= p.length
        # equal rows dominate each other: only the later one is dropped
        same = sub & (p.length == p.length[a]) & ~np.any(p.good ^ p.good[a], axis=1) \
            & ~np.any(p.bad ^ p.bad[a], axis=1)
        out |= sub & (rows != a) & (~same | (rows > a))
    return out
