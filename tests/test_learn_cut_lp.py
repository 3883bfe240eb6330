"""The cut LP (`pomcp_jax.learn.cut_lp`) against brute force over all 2^R hypotheses of random
selection problems: its bound never exceeds the optimum, no candidate's reduced-cost bound
exceeds the cheapest hypothesis holding it, and a search that ends with it proves only
true optima."""

import pytest
from test_learn_reduce import cheapest_holding, conflicting_problem, optimum, random_problem

from pomcp_jax.learn import cut_lp
from pomcp_jax.learn import exact as X

CASES = [(make, seed, penalty) for make in (random_problem, conflicting_problem)
         for seed in range(25) for penalty in (1, 3)]


@pytest.mark.parametrize("make,seed,penalty", CASES)
def test_the_bound_and_each_candidates_bound_hold(make, seed, penalty):
    p = make(seed, penalty)
    lp = cut_lp.solve(p)
    assert lp.bound <= optimum(p)
    # no H holding r costs less than r's bound
    assert (lp.bound <= lp.members).all() and (lp.members <= cheapest_holding(p)).all()


def test_the_bound_is_mostly_the_optimum():
    problems = [random_problem(seed, 1) for seed in range(40)]
    assert sum(cut_lp.solve(p).bound == optimum(p) for p in problems) >= 36


@pytest.mark.parametrize("make,seed,penalty", CASES)
def test_a_search_stopped_early_and_ended_by_the_cut_lp_proves_only_optima(make, seed,
                                                                          penalty):
    p = make(seed, penalty)
    best = optimum(p)
    prep = X.prepare(p, anchors=0, cover_cells=0, max_relative=0)  # little proven here
    stopped = X.search(prep, conflicts=1, first_pool=1, conflict_pool=0)
    ended = X.search(prep, conflicts=1, first_pool=1, conflict_pool=0,
                     cut_lp_cells=10 ** 9)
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
                           cut_lp_cells=10 ** 9).optimal
    assert opened >= 10 and closed >= opened // 2
