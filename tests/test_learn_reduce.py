"""The exact reductions and the proof never change the optimum: on many small random
selection problems, brute force over all 2^R hypotheses agrees with every reduced problem
and with `exact.solve`, and every bound it reports is at most the true optimum."""


import numpy as np
import pytest

from pomcp_jax.learn import bounds as B
from pomcp_jax.learn import exact as X
from pomcp_jax.learn import reduce as R


def random_problem(seed: int, penalty: int):
    """A random problem whose rules are often duplicates, dominated or unpaying (so that
    every reduction has something to do); positives can be violated (rules over R)."""
    rng = np.random.default_rng(seed)
    r, e = rng.integers(3, 11), rng.integers(4, 24)
    pos = rng.random((r, e)) < rng.uniform(0.1, 0.6)
    bad = rng.random((r, e)) < rng.uniform(0.0, 0.3)
    for i in range(1, r):  # copies and weaker copies of earlier rules
        if rng.random() < 0.3:
            j = rng.integers(i)
            pos[i] = pos[j] & (rng.random(e) < 0.8)
            bad[i] = bad[j] | (rng.random(e) < 0.1)
    positive = rng.random(e) < 0.55
    weight = rng.integers(1, 5, e)
    length = rng.integers(1, 7, r)
    return R.from_bool(pos, bad, positive, weight, length, penalty)


def all_costs(p: R.Problem) -> np.ndarray:
    """int64[2^R]: f(H) for every subset H (bit i of the index = candidate i)."""
    good, bad = p.unpacked()
    subsets = ((np.arange(2 ** p.size)[:, None] >> np.arange(p.size)) & 1).astype(bool)
    g = (subsets.astype(int) @ good.astype(int)) > 0
    b = (subsets.astype(int) @ bad.astype(int)) > 0
    lost = (p.positive & ~(g & ~b)) | (~p.positive & b)
    return p.constant + subsets @ p.length + p.penalty * (lost @ p.weight)


def optimum(p: R.Problem) -> int:
    return int(all_costs(p).min())


def cheapest_holding(p: R.Problem) -> np.ndarray:
    """int64[R]: the cheapest f(H) over the hypotheses H that hold each candidate."""
    costs = all_costs(p)
    holds = (np.arange(len(costs))[:, None] >> np.arange(p.size)) & 1
    return np.array([costs[holds[:, r] == 1].min() for r in range(p.size)])


CASES = [(seed, penalty) for seed in range(150) for penalty in (1, 2, 5)]


@pytest.mark.parametrize("seed,penalty", CASES[::3] + CASES[1::7])
def test_every_reduction_keeps_the_brute_force_optimum(seed, penalty):
    p = random_problem(seed, penalty)
    best = optimum(p)
    assert optimum(R.drop_unpaying(p)) == best
    assert optimum(R.merge_identical(p)) == best
    costs = all_costs(p)
    assert (all_costs(R.merge_examples(p)) == costs).all()  # every H, not just the best
    for incumbent in sorted(set(costs.tolist()))[:3]:  # the optimum and worse incumbents
        for bounds in (B.member_bounds, B.cover_bounds, B.relative_bounds):
            kept = p.take(B.eliminate(p, incumbent, bounds=bounds)[0])
            assert min(optimum(kept), incumbent) == best
    undominated = p.take(~R.dominated(p, np.arange(p.size)))
    assert optimum(undominated) == best


@pytest.mark.parametrize("seed,penalty", CASES)
def test_exact_solve_proves_the_brute_force_optimum(seed, penalty):
    p = random_problem(seed, penalty)
    proof = X.solve(p, time_limit=20, first_pool=4, anchors=3)
    assert proof.optimal and proof.bound == proof.cost == optimum(p)
    assert p.cost(np.searchsorted(p.ids, proof.chosen)) == proof.cost


@pytest.mark.parametrize("seed", range(150))
def test_bounds_never_exceed_what_a_hypothesis_costs(seed):
    p = random_problem(seed, 1 + seed % 3)
    costs, cheapest = all_costs(p), cheapest_holding(p)
    for lb in (B.simple_bounds(p), B.member_bounds(p), B.cover_bounds(p),
               B.cover_bounds(p, levels=2), B.relative_bounds(p),
               B.relative_bounds(p, int(costs.min()) + 3, block=2)):
        for r in range(p.size):
            assert lb[r] <= cheapest[r]
    assert B.threshold_bound(p) <= costs[1:].min()
    # a stopped search (one conflict per pool) still reports a bound <= the optimum
    proof = X.solve(p, time_limit=20, conflicts=1, first_pool=2, anchors=0)
    assert proof.bound <= optimum(p) <= proof.cost


def test_the_covering_bound_counts_the_rules_a_hypothesis_needs():
    # three clean rules of length 1, each deriving two positives of weight 1: the optimum
    # takes all three (cost 3). The other bounds allow one rule's length (1); the covering
    # bound prices each positive at 1/2 of a rule and is exact.
    pos = np.kron(np.eye(3, dtype=bool), np.ones((1, 2), bool))  # r_i derives e_2i, e_2i+1
    p = R.from_bool(pos, np.zeros_like(pos), np.ones(6, bool), np.ones(6, np.int64),
                    np.ones(3, np.int64), 1)
    assert optimum(p) == 3
    assert B.member_bounds(p).max() == 1 and B.threshold_bound(p) == 1
    assert (B.cover_bounds(p) == 3).all()


def test_the_covering_bound_is_often_the_stronger_one():
    stronger = equal = 0
    for seed in range(150):
        p = random_problem(seed, 1 + seed % 3)
        cover, member = B.cover_bounds(p), B.member_bounds(p)
        assert (cover >= member).all()
        stronger += int((cover > member).sum())
        equal += int((cover == member).sum())
    assert stronger > 0.2 * (stronger + equal)


def test_nothing_to_choose_gives_the_empty_hypothesis_proven():
    p = R.from_bool(np.zeros((3, 5), bool), np.zeros((3, 5), bool), np.ones(5, bool),
                    np.ones(5), np.full(3, 2), 1)
    proof = X.solve(p)
    assert proof.chosen == () and proof.optimal and proof.cost == 5


def test_merge_identical_is_exact_when_every_hash_collides(monkeypatch):
    p = random_problem(11, 1)
    want = R.merge_identical(p).ids
    monkeypatch.setattr(R, "row_keys", lambda words: np.zeros(len(words), np.uint64))
    assert (R.merge_identical(p).ids == want).all()


def conflicting_problem(seed: int, penalty: int):
    """A random problem with planted conflicts (the traces' noise: the same context, a
    different action): counterexamples violated by exactly the rules that derive a
    positive no rule violates, and others violated by a superset of them."""
    rng = np.random.default_rng(seed)
    p = random_problem(seed, penalty)
    good, bad = p.unpacked()
    e = len(p.weight)
    positives = np.flatnonzero(p.positive)
    negatives = np.flatnonzero(~p.positive)
    for n in negatives:
        if len(positives) and rng.random() < 0.6:
            i = rng.choice(positives)
            bad[:, i] = False  # no rule violates it
            bad[:, n] = good[:, i] | (rng.random(p.size) < 0.2 * (rng.random() < 0.5))
    weight = rng.integers(1, 5, e)
    return R.from_bool(good, bad, p.positive, weight, p.length, penalty)


@pytest.mark.parametrize("seed,penalty", CASES[::2])
def test_netting_out_conflicts_keeps_every_cost_and_relaxing_never_raises_one(seed, penalty):
    p = conflicting_problem(seed, penalty)
    costs = all_costs(p)
    merged = R.merge_examples(p)
    netted = R.cancel_conflicts(merged)
    assert (all_costs(netted) == costs).all()  # every H, not just the best
    fused = R.merge_examples(p, net_conflicts=True)
    assert (all_costs(fused) == costs).all() and fused.constant == netted.constant
    assert (fused.weight > 0).all()
    relaxed = R.relax_conflicts(netted)
    assert (all_costs(relaxed) <= costs).all()
    assert relaxed.constant >= netted.constant >= merged.constant
    for incumbent in sorted(set(costs.tolist()))[:3]:  # the bounds of the relaxation hold
        kept = p.take(B.eliminate(relaxed, incumbent, bounds=B.cover_bounds)[0])
        assert min(optimum(kept), incumbent) == costs.min()
    proof = X.solve(p, time_limit=20, first_pool=4, anchors=3)
    assert proof.optimal and proof.cost == costs.min()


def test_conflicts_are_netted_out_often_and_raise_the_bound():
    netted = relaxed = raised = 0
    for seed in range(150):
        p = conflicting_problem(seed, 1)
        merged = R.merge_examples(p)
        exact, loose = R.cancel_conflicts(merged), R.relax_conflicts(merged)
        netted += exact.constant > merged.constant
        relaxed += loose.constant > exact.constant
        raised += B.threshold_bound(loose) > B.threshold_bound(merged)
    assert netted > 50 and relaxed > 20 and raised > 20


def test_a_conflicting_pair_costs_its_lighter_example_whatever_h_is():
    # one rule derives the positive (weight 3) and violates the counterexample (weight 2):
    # H = {} pays 3, H = {r} pays 2 + its length 1; netted: constant 2, the positive at 1
    p = R.from_bool(np.array([[True, True]]), np.array([[False, True]]),
                    np.array([True, False]), np.array([3, 2]), np.array([1]), 1)
    netted = R.cancel_conflicts(p)
    assert netted.constant == 2 and netted.weight.tolist() == [1, 0]
    assert all_costs(netted).tolist() == all_costs(p).tolist() == [3, 3]


@pytest.mark.parametrize("rows,columns", [(1, 1), (7, 9), (64, 64), (130, 65), (4100, 3)])
def test_transpose_swaps_rows_and_columns(rows, columns):
    bits = np.random.default_rng(rows).random((rows, columns)) < 0.4
    from pomcp_jax.learn.coverage import pack

    swapped = R.transpose(pack(bits), columns)
    assert (R.unpack(swapped, rows) == bits.T).all()
    assert (R.transpose(swapped, rows) == pack(bits)).all()


def test_merge_examples_is_exact_when_every_hash_collides(monkeypatch):
    p = conflicting_problem(5, 1)
    want = all_costs(R.merge_examples(p))
    monkeypatch.setattr(R, "row_keys", lambda words: np.zeros(len(words), np.uint64))
    merged = R.merge_examples(p)
    assert (all_costs(merged) == want).all() and len(merged.weight) < len(p.weight)


@pytest.mark.parametrize("seed", range(0, 150, 5))
@pytest.mark.parametrize("gates", [{"cover_cells": 0}, {"rounds_until": 1},
                                   {"max_relative": 0, "max_dominance": 0}])
def test_every_gate_of_prepare_keeps_the_proof_exact(seed, gates):
    p = conflicting_problem(seed, 1 + seed % 3)
    proof = X.search(X.prepare(p, anchors=3, **gates), time_limit=20, first_pool=4)
    assert proof.optimal and proof.cost == optimum(p)
    assert p.cost(np.searchsorted(p.ids, proof.chosen)) == proof.cost


def test_row_keys_tell_apart_rows_that_differ_in_the_top_bits():
    # bitsets often differ only in high bits; a plain weighted sum mod 2^64 maps every
    # one-hot top-bit row to the same key, and merging then falls back to the slow path
    from pomcp_jax.learn.coverage import row_keys

    rows = np.zeros((96, 3), np.uint64)
    for i in range(96):
        rows[i, i % 3] = np.uint64(1) << np.uint64(63 - i // 3)
    keys = row_keys(np.concatenate([rows, rows[:5]]))
    assert len(np.unique(keys[:96])) == 96 and (keys[96:] == keys[:5]).all()
    assert (row_keys(rows, block=7) == keys[:96]).all()  # blocks do not change a key
