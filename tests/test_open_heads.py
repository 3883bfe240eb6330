"""benchmarks/open_heads.py's cut LP bound never exceeds the brute-force optimum of random
selection problems (their cuts and the integer Lagrangian are valid), and is tight on most;
its reduced-cost bound of a candidate never exceeds the cheapest hypothesis holding it.
It needs HiGHS's Python module (`pip install highspy`), which the package does not."""

import contextlib
import io
import os
import sys

import pytest
from test_learn_reduce import cheapest_holding, conflicting_problem, optimum, random_problem

pytest.importorskip("highspy")
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benchmarks"))
from open_heads import solve_cut_lp

CASES = [(make, seed, penalty) for make in (random_problem, conflicting_problem)
         for seed in range(20) for penalty in (1, 3)]


@pytest.mark.parametrize("make,seed,penalty", CASES)
def test_the_cut_lp_bound_and_its_reduced_cost_bounds_hold(make, seed, penalty):
    p = make(seed, penalty)
    with contextlib.redirect_stdout(io.StringIO()):
        lp, _ = solve_cut_lp(p, 30.0)
    assert lp.bound <= optimum(p)
    # no H holding r costs less than r's bound
    assert (lp.bound <= lp.members).all() and (lp.members <= cheapest_holding(p)).all()


def test_the_cut_lp_bound_is_mostly_the_optimum():
    problems = [random_problem(seed, 1) for seed in range(40)]
    with contextlib.redirect_stdout(io.StringIO()):
        tight = sum(solve_cut_lp(p, 30.0)[0].bound == optimum(p) for p in problems)
    assert tight >= 36
