import clingo
import numpy as np
import pytest

from pomcp_jax.learn.select import WeakConstraint, brute_force, objective, select, weak_costs


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("penalty", [None, 1, 3])
def test_clingo_optimum_equals_brute_force_over_two_rules(seed, penalty):
    rng = np.random.default_rng(seed)
    r, e = 7, 25
    pos, bad = rng.random((r, e)) < 0.35, rng.random((r, e)) < 0.1
    positive, w = rng.random(e) < 0.6, rng.integers(1, 4, e)
    length = rng.integers(2, 6, r)
    sel = select(pos, bad, positive, w, length, max_rules=2, penalty=penalty)
    assert sel.optimal
    got = objective(sel.chosen, pos, bad, positive, w, length, penalty)
    assert got == brute_force(pos, bad, positive, w, length, 2, penalty)


def test_weak_costs_match_clingo_model_cost():
    rng = np.random.default_rng(1)
    m = 4
    contexts = {"dist": rng.integers(0, 10, (5, m)), "guess": rng.integers(0, 11, (5, m)) * 10,
                "min_dist": rng.random((5, m)) < 0.5}
    cs = (WeakConstraint("dist", 1, 1), WeakConstraint("guess", -1, 2, "min_dist"))
    for u in range(5):
        for g in range(m):
            facts = " ".join(f"dist({i},{contexts['dist'][u, i]}). guess({i},"
                             f"{contexts['guess'][u, i]})." for i in range(m))
            facts += " ".join(f" min_dist({i})." for i in range(m) if contexts["min_dist"][u, i])
            prog = facts + f" target({g}).\n" + "\n".join(c.text("target") for c in cs)
            ctl = clingo.Control(["--warn=none"])
            ctl.add("base", [], prog)
            ctl.ground([("base", [])])
            costs = []
            ctl.solve(on_model=lambda mdl, c=costs: c.append(list(mdl.cost)))
            ours = weak_costs(cs, contexts, np.array([u]), np.array([g]))[0].tolist()
            # clingo leaves out levels that have no ground weak constraint
            k = len(costs[-1])
            assert costs[-1] == ours[len(ours) - k:] and not any(ours[:len(ours) - k])


@pytest.mark.parametrize("seed", range(4))
def test_exact_reductions_keep_the_optimum(seed):
    """Dominated and unpaying candidates are dropped; the optimum over the rest (brute force
    over <= 3 rules) equals the optimum over all candidates."""
    from pomcp_jax.learn.select import useful

    rng = np.random.default_rng(100 + seed)
    r, e = 9, 30
    pos, bad = rng.random((r, e)) < 0.4, rng.random((r, e)) < 0.08
    pos[1], bad[1] = pos[0], bad[0]  # a duplicate
    pos[2], bad[2] = pos[0] & (rng.random(e) < 0.5), bad[0] | bad[3]  # dominated by 0
    positive, w = rng.random(e) < 0.6, rng.integers(1, 4, e)
    length = rng.integers(2, 6, r)
    length[1] = length[2] = length[0] + 1
    for penalty in (None, 1):
        keep = np.flatnonzero(useful(pos, bad, positive, w, length, penalty))
        assert 1 not in keep and 2 not in keep
        full = brute_force(pos, bad, positive, w, length, 3, penalty)
        assert brute_force(pos[keep], bad[keep], positive, w, length[keep], 3,
                           penalty) == full
        sel = select(pos, bad, positive, w, length, penalty=penalty)
        assert sel.optimal
        assert objective(sel.chosen, pos, bad, positive, w, length, penalty) == full


def test_no_useful_candidate_gives_the_empty_hypothesis():
    pos = np.zeros((3, 5), bool)
    sel = select(pos, pos, np.ones(5, bool), np.ones(5), np.full(3, 2), penalty=1)
    assert sel.chosen == () and sel.optimal and sel.penalty == 5
