"""The cut LP (`pomcp_jax.learn.cut_lp`) against brute force over all 2^R hypotheses of random
selection problems: every row it separates holds for every hypothesis, its bound (with either
LP solver) never exceeds the optimum, no candidate's reduced-cost bound exceeds the cheapest
hypothesis holding it, and a search that ends with it proves only true optima."""

import importlib.util

import numpy as np
import pytest
from test_learn_reduce import cheapest_holding, conflicting_problem, optimum, random_problem

from pomcp_jax.learn import cut_lp
from pomcp_jax.learn import exact as X
from pomcp_jax.learn import reduce as R

CASES = [(make, seed, penalty) for make in (random_problem, conflicting_problem)
         for seed in range(25) for penalty in (1, 3)]
SOLVERS = ["scipy", pytest.param("highspy", marks=pytest.mark.skipif(
    importlib.util.find_spec("highspy") is None, reason="the prove extra is not installed"))]


def assert_the_bounds_hold(p, known, **options):
    """The LP's bound and each candidate's, with reduced-cost fixing against a known cost
    (None, or the optimum + `known`)."""
    lp = cut_lp.solve(p, known=None if known is None else optimum(p) + known, **options)
    assert lp.bound <= optimum(p)
    # no H holding r costs less than r's bound
    assert (lp.bound <= lp.members).all() and (lp.members <= cheapest_holding(p)).all()


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("make,seed,penalty", CASES)
@pytest.mark.parametrize("known", [None, 0, 2])
def test_the_bound_and_each_candidates_bound_hold(make, seed, penalty, solver, known):
    """Also with reduced-cost fixing against a known cost (the optimum, or 2 above it)."""
    assert_the_bounds_hold(make(seed, penalty), known, solver=solver)


@pytest.mark.parametrize("make,seed,penalty", CASES)
@pytest.mark.parametrize("known", [None, 2])
def test_with_one_pair_row_a_round_the_bounds_still_hold(make, seed, penalty, known):
    """The cap (on these small problems the default one is never reached): the rounds then
    end on other rows than with every pair row, with valid bounds."""
    assert_the_bounds_hold(make(seed, penalty), known, max_pairs=1)


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("max_pairs", [cut_lp.MAX_PAIRS, 1])
def test_the_bound_is_mostly_the_optimum_and_so_is_the_rounded_solution(solver, max_pairs):
    problems = [random_problem(seed, 1) for seed in range(40)]
    lps = [cut_lp.solve(p, solver=solver, max_pairs=max_pairs) for p in problems]
    for p, lp in zip(problems, lps):
        assert lp.rounded_cost == p.cost(lp.rounded) >= optimum(p)
    assert sum(lp.bound == optimum(p) for p, lp in zip(problems, lps)) >= 36
    assert sum(lp.rounded_cost == optimum(p) for p, lp in zip(problems, lps)) >= 30


def test_a_deadline_gone_by_solves_nothing_and_claims_nothing():
    p = random_problem(0, 1)
    lp = cut_lp.solve(p, deadline=0.0)
    assert lp.rounds == 0 and not lp.complete and lp.bound < 0
    assert (lp.members <= cheapest_holding(p)).all()


@pytest.mark.parametrize("make,seed,penalty", CASES)
def test_a_search_stopped_early_and_ended_by_the_cut_lp_proves_only_optima(make, seed,
                                                                          penalty):
    p = make(seed, penalty)
    best = optimum(p)
    prep = X.prepare(p, anchors=0, cover_cells=0, max_relative=0)  # little proven here
    stopped = X.search(prep, conflicts=1, first_pool=1, conflict_pool=0)
    ended = X.search(prep, conflicts=1, first_pool=1, conflict_pool=0,
                     prove_lp=True)
    for proof in (stopped, ended):
        assert proof.bound <= best <= proof.cost
        assert proof.optimal == (proof.cost == proof.bound)
    assert ended.bound >= stopped.bound and ended.cost <= stopped.cost


def test_the_cut_lp_proves_heads_the_stopped_search_leaves_open():
    opened = closed = 0
    for seed in range(60):
        p = conflicting_problem(seed, 1)
        prep = X.prepare(p, anchors=0, cover_cells=0, max_relative=0)
        if X.search(prep, conflicts=1, first_pool=1, conflict_pool=0).optimal:
            continue
        opened += 1
        closed += X.search(prep, conflicts=1, first_pool=1, conflict_pool=0,
                           prove_lp=True).optimal
    assert opened >= 10 and closed >= opened // 2


def spread_problem(seed: int):
    """Rules of the kind that defeat the cover cuts with one n: each derives most positives
    and violates its own few counterexamples."""
    rng = np.random.default_rng(seed)
    r, q, n = rng.integers(6, 12), rng.integers(1, 4), rng.integers(4, 10)
    good = np.concatenate([rng.random((r, q)) < 0.8, np.zeros((r, n), bool)], 1)
    bad = np.concatenate([np.zeros((r, q), bool), rng.random((r, n)) < 2 / n], 1)
    positive = np.arange(q + n) < q
    return R.from_bool(good, bad, positive, rng.integers(1, 4, q + n), rng.integers(1, 4, r), 1)


def every_hypothesis(p):
    """(x, z) float[2^R, R], float[2^R, E]: each subset H as 0/1 vectors, z = the examples
    it loses."""
    good, bad = p.unpacked()
    x = ((np.arange(2 ** p.size)[:, None] >> np.arange(p.size)) & 1).astype(float)
    derives, violates = (x @ good) > 0, (x @ bad) > 0
    return x, ((p.positive & ~(derives & ~violates)) | (~p.positive & violates)).astype(float)


def spread_solution(p, rng):
    """A fractional (x, z) of the kind the cuts are for: every rule a little (about 1 over
    the rules deriving a positive), z at the least the pair rows and cover rows allow."""
    good, bad = p.unpacked()
    x = rng.uniform(0.5, 1.0, p.size) / max(int(good.sum(0).max()), 1)
    z = (bad * x[:, None]).max(0, initial=0.0)
    lost = np.clip(1 - x @ good, 0, 1)
    return x, np.where(p.positive, np.maximum(z, lost), z)


@pytest.mark.parametrize("make,seed", [(make, seed) for make in (random_problem, spread_problem)
                                       for seed in range(30)])
def test_every_separated_row_holds_for_every_hypothesis(make, seed):
    rng = np.random.default_rng(seed)
    p = make(seed, 1) if make is random_problem else make(seed)
    good, bad = p.unpacked()
    x, z = spread_solution(p, rng)
    pairs, cuts = cut_lp.separate(good, bad, p.positive, x, z)
    hx, hz = every_hypothesis(p)
    v = np.concatenate([hx, hz], 1)  # every H as a point of the LP's columns
    for row in cuts:
        assert (v[:, row].sum(1) >= 1).all(), row
    for zn, xr in pairs:
        assert (v[:, zn] >= v[:, xr]).all()


@pytest.mark.parametrize("seed", range(30))
def test_a_round_adds_the_most_violated_pair_rows_up_to_its_cap(seed):
    rng = np.random.default_rng(seed)
    p = spread_problem(seed)
    good, bad = p.unpacked()
    x, z = spread_solution(p, rng)
    z = z * rng.uniform(0.0, 1.0, len(z))  # pair rows violated by different amounts
    every, cuts = cut_lp.separate(good, bad, p.positive, x, z, max_pairs=None)

    def violation(pair):
        return x[pair[1]] - z[pair[0] - p.size]

    for cap in (1, 3, len(every)):
        pairs, capped_cuts = cut_lp.separate(good, bad, p.positive, x, z, max_pairs=cap)
        assert len(pairs) == min(cap, len(every))
        kept = {tuple(q) for q in pairs}
        assert kept <= {tuple(q) for q in every}
        left = [violation(q) for q in every if tuple(q) not in kept]
        assert min(map(violation, pairs)) >= max(left, default=-np.inf)
        assert len(capped_cuts) == len(cuts)  # the cap is the pair rows' only
        assert all((a == b).all() for a, b in zip(capped_cuts, cuts))
    with pytest.raises(ValueError, match="max_pairs"):
        cut_lp.solve(p, max_pairs=0)  # it would end "complete" with pair rows violated


def test_cuts_with_several_counterexamples_are_found_and_cut_off_the_point():
    found = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        p = spread_problem(seed)
        good, bad = p.unpacked()
        x, z = spread_solution(p, rng)
        v = np.concatenate([x, z])
        for row in cut_lp.separate(good, bad, p.positive, x, z)[1]:
            if len(np.intersect1d(row, p.size + np.flatnonzero(~p.positive))) > 1:
                found += 1
                assert v[row].sum() < 1
    assert found >= 20


def test_the_greedy_hitting_set_ends_where_the_solver_returns_a_z_below_zero():
    """HiGHS returns values within its tolerance of the bounds: a z_n of -1e-8 on an example
    that no rule left violates made the greedy choose that n forever once the rules left
    could not be hit (a round of `exit` at --fraction 0.5 never ended)."""
    violates = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]], bool)  # rule 2: none
    x = np.full(3, 0.3)
    z = np.array([0.0, 0.1, -1e-8, 0.0])  # example 3 is the positive e
    hit = cut_lp.greedy_hitting_set(violates, x, z, e=3)
    assert hit.tolist() == [0, 1]  # z_e + z_0 + z_1 + x_2 = 0.4 < 1
