"""HiGHS's branch and bound on the cut LP's rows (`pomcp_jax.learn.mip`) against brute force
over all 2^R hypotheses of random selection problems: from the cover rows alone (every pair
row then comes lazily) and from the cut LP's rows, over every candidate or a subset, it
proves only the optimum over the candidates it was given; stopped early it claims nothing
and its bound still holds; and a search that ends with it proves only true optima."""

import numpy as np
import pytest
from test_learn_reduce import all_costs, conflicting_problem, optimum, random_problem

from pomcp_jax.learn import cut_lp, mip
from pomcp_jax.learn import exact as X

pytest.importorskip("highspy")

CASES = [(make, seed, penalty) for make in (random_problem, conflicting_problem)
         for seed in range(20) for penalty in (1, 3)]


def optimum_over(p, candidates) -> int:
    """The cheapest H that holds only `candidates`."""
    subsets = (np.arange(2 ** p.size)[:, None] >> np.arange(p.size)) & 1
    inside = ~subsets[:, np.setdiff1d(np.arange(p.size), candidates)].any(1)
    return int(all_costs(p)[inside].min())


@pytest.mark.parametrize("make,seed,penalty", CASES)
def test_from_the_cover_rows_alone_the_pair_rows_come_lazily_to_the_optimum(make, seed,
                                                                           penalty):
    p = make(seed, penalty)
    good, _ = p.unpacked()
    rows = cut_lp.first_rows(good, p.positive)
    found = mip.solve(p, rows, np.arange(p.size), ())
    assert found.proven and found.cost == p.cost(found.chosen) == optimum(p)
    assert found.lower == found.cost


@pytest.mark.parametrize("make,seed,penalty", CASES)
def test_over_a_subset_from_the_cut_lp_rows_it_proves_that_subsets_optimum(make, seed,
                                                                          penalty):
    p = make(seed, penalty)
    rng = np.random.default_rng(seed)
    candidates = np.flatnonzero(rng.random(p.size) < 0.6)
    lp = cut_lp.solve(p, max_rounds=2)  # rows of an LP stopped early: still valid
    found = mip.solve(p, lp.rows, candidates, ())
    assert set(found.chosen) <= set(candidates.tolist())
    assert found.proven and found.cost == p.cost(found.chosen) == optimum_over(p, candidates)


@pytest.mark.parametrize("seed", range(10))
def test_stopped_by_its_limits_it_claims_nothing_and_its_bound_holds(seed):
    p = random_problem(seed, 1)
    good, _ = p.unpacked()
    for limits in ({"deadline": 0.0}, {"node_limit": 0}):
        found = mip.solve(p, cut_lp.first_rows(good, p.positive), np.arange(p.size), (),
                          **limits)
        assert found.cost == p.cost(found.chosen) >= optimum(p) >= found.lower
        assert not found.proven or found.cost == optimum(p)
    assert mip.solve(p, cut_lp.first_rows(good, p.positive), np.arange(p.size), (),
                     deadline=0.0).rounds == 0


@pytest.mark.parametrize("solver", ["highspy", "scipy"])
@pytest.mark.parametrize("limit", ["conflicts, no clingo", "conflicts", "seconds"])
@pytest.mark.parametrize("make,seed,penalty", CASES)
def test_a_search_ended_by_either_last_step_proves_only_optima(make, seed, penalty, solver,
                                                              limit):
    """highspy: the cut LP stops when its bound stalls, clingo runs where the fixing keeps
    few candidates, the MIP where that proves nothing; scipy: only clingo."""
    p = make(seed, penalty)
    best = optimum(p)
    prep = X.prepare(p, anchors=0, cover_cells=0, max_relative=0)  # little proven here
    limits = ({"time_limit": 5.0} if limit == "seconds" else
              {"conflicts": 1, "conflict_pool": 0 if "no clingo" in limit else 1024})
    ended = X.search(prep, first_pool=1, prove_lp=True, lp_solver=solver, **limits)
    assert ended.bound <= best <= ended.cost
    assert ended.optimal == (ended.cost == ended.bound) == (ended.proof is not None)
    assert solver == "highspy" or ended.proof != "mip"


def stopped_lps(seeds: int = 40):
    """(problem, prepared, an LP stopped after one round) of planted-conflict problems with
    a candidate left."""
    for seed in range(seeds):
        p = conflicting_problem(seed, 1)
        prep = X.prepare(p, anchors=0, cover_cells=0, max_relative=0)
        if prep.left:
            yield p, prep, cut_lp.solve(prep.p, max_rounds=1, known=prep.cost)


def test_the_mip_proves_heads_the_stopped_cut_lp_leaves_open():
    """An LP stopped after one round keeps most candidates; the MIP on them and its rows
    still proves the optimum."""
    opened = 0
    for p, prep, lp in stopped_lps():
        if lp.bound >= min(prep.cost, lp.rounded_cost):
            continue
        opened += 1
        end = X.with_cut_lp(prep, prep.best, prep.cost, 0, np.inf, 1, 0, lp,
                            solver="highspy")
        assert end.proof == "mip" and end.cost == optimum(p)
    assert opened >= 10


def test_under_a_conflict_limit_the_last_steps_run_without_a_clock(monkeypatch):
    """The head's time may be spent by the LP: clingo then still searches to its conflict
    limit (it was given 0.05 s), and the MIP to its node limit."""
    from pomcp_jax.learn import select as S

    seen = []
    select, solve = S.select, mip.solve
    monkeypatch.setattr(S, "select", lambda *a, **k: seen.append(k["time_limit"]) or
                        select(*a, **k))
    monkeypatch.setattr(mip, "solve", lambda *a, **k: seen.append(k["deadline"]) or
                        solve(*a, **k))
    for _, prep, lp in stopped_lps():
        X.with_cut_lp(prep, prep.best, prep.cost, 0, 0.0, 20_000, 1024, lp, solver="highspy")
    assert len(seen) >= 10 and all(limit is None for limit in seen)


def test_on_the_clock_the_first_pool_gets_little_time_where_the_cut_lp_follows(monkeypatch):
    """With `prove_lp` clingo's first pool only seeds the LP's known cost: at most
    `LP_FIRST_POOL` seconds of a long time limit, where it gets a third without the LP."""
    from pomcp_jax.learn import select as S

    select, seen = S.select, []
    monkeypatch.setattr(S, "select", lambda *a, **k: seen.append(k["time_limit"]) or
                        select(*a, **k))
    for seed in range(40):
        prep = X.prepare(conflicting_problem(seed, 1), anchors=0, cover_cells=0,
                         max_relative=0)
        if prep.left < 2:  # the first pool then holds every candidate left
            continue
        firsts = {}
        for prove_lp in (False, True):
            seen.clear()
            X.search(prep, time_limit=600.0, first_pool=1, prove_lp=prove_lp)
            firsts[prove_lp] = seen[0]
        assert firsts[True] <= X.LP_FIRST_POOL < 100 < firsts[False] <= 200
        return
    pytest.fail("no problem with two candidates left")
