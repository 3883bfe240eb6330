"""What the compiled masks compute, and that they behave as JAX functions should."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import domains
from pomcp_jax.asp import compile_rules, random_contexts

ROCKSAMPLE = domains.make("rocksample", size=12, rocks=4).signature
BATTERY = domains.make("battery").signature
PAPER = "rules/rocksample_paper.lp"


def _rocks(**overrides):
    """One RockSample context: 4 far, unpromising, unsampled rocks, then `overrides`."""
    ctx = {"guess": np.array([50, 50, 50, 50]), "dist": np.array([9, 9, 9, 9]),
           "delta_x": np.array([0, 0, 0, 0]), "delta_y": np.array([0, 0, 0, 0]),
           "min_dist": np.zeros(4, bool), "max_dist": np.zeros(4, bool),
           "best_guess": np.zeros(4, bool), "worst_guess": np.zeros(4, bool),
           "sampled": np.zeros(4, bool), "num_sampled": np.array(0)}
    ctx.update({k: np.asarray(v) for k, v in overrides.items()})
    return ctx


def _suggested(rules, ctx):
    return set(np.flatnonzero(np.asarray(rules.mask(ctx, xp=np))).tolist())


def test_paper_rules_move_east_towards_the_adjacent_rock_and_check_it():
    rules = compile_rules(PAPER, ROCKSAMPLE)
    ctx = _rocks(dist=[1, 9, 9, 9], delta_x=[1, 0, 0, 0], min_dist=[True, False, False, False])
    assert _suggested(rules, ctx) == {1, 5}  # east, check(0)
    assert np.asarray(rules.derived(ctx, xp=np)["target"]).tolist() == [True, False, False, False]


def test_paper_rules_prefer_the_min_dist_rock_with_the_higher_guess_at_level_two():
    rules = compile_rules(PAPER, ROCKSAMPLE)
    # rock 0 is adjacent (min_dist, guess 10); rock 1 is far but 80% (not min_dist):
    # level 2 gives rock 0 cost -10 and rock 1 cost 0, so rock 0 wins despite any distance.
    ctx = _rocks(guess=[10, 80, 50, 50], dist=[1, 6, 9, 9], delta_x=[-1, 3, 0, 0],
                 min_dist=[True, False, False, False])
    assert np.asarray(rules.derived(ctx, xp=np)["target"]).tolist() == [True, False, False, False]
    assert _suggested(rules, ctx) == {3, 5}  # west, check(0)


def test_paper_rules_keep_every_tied_target_brave():
    rules = compile_rules(PAPER, ROCKSAMPLE)
    ctx = _rocks(guess=[70, 70, 50, 50], dist=[4, 4, 9, 9], delta_x=[2, -2, 0, 0])
    assert np.asarray(rules.derived(ctx, xp=np)["target"]).tolist() == [True, True, False, False]
    assert _suggested(rules, ctx) == {1, 3}  # east and west: both optimal targets


def test_paper_rules_sample_when_on_a_likely_good_target():
    rules = compile_rules(PAPER, ROCKSAMPLE)
    ctx = _rocks(guess=[90, 50, 50, 50], dist=[0, 9, 9, 9], min_dist=[True, False, False, False])
    assert _suggested(rules, ctx) == {4}


def test_battery_rules_suggest_advance_when_the_station_is_near():
    rules = compile_rules("rules/battery_paper.lp", BATTERY)
    guess = np.full(11, 0)
    guess[0] = 100
    ctx = {"guess": guess, "dist_next": np.array(3), "at_station": np.array(True)}
    # a level known for sure (0 here) matches no guess literal: values are capped at 90,
    # the space the rules were learned on (see the file), so only advance holds
    assert _suggested(rules, ctx) == {1}
    ctx["guess"] = np.array([100, 90, 70, 50, 30, 10, 0, 0, 0, 0, 0])
    # uncertain: guess(1..4, 90..30) satisfies check (V >= 20, L <= 4) and recharge
    assert _suggested(rules, ctx) == {0, 1, 2}
    ctx["dist_next"] = np.array(5)
    ctx["at_station"] = np.array(False)
    assert _suggested(rules, ctx) == {0}


def test_choice_without_weak_constraints_makes_every_candidate_brave():
    rules = compile_rules("{ target(R) : guess(R,V), V >= 60 }. east :- target(R), dist(R,0).",
                          ROCKSAMPLE)
    ctx = _rocks(guess=[60, 70, 0, 0], dist=[3, 0, 0, 0])
    assert np.asarray(rules.derived(ctx, xp=np)["target"]).tolist() == [True, True, False, False]
    assert _suggested(rules, ctx) == {1}


def test_choice_lower_bound_above_candidates_is_unsatisfiable_and_suggests_nothing():
    rules = compile_rules("2 { target(R) : guess(R,V), V >= 60 }. north :- sampled(_).",
                          ROCKSAMPLE)
    assert _suggested(rules, _rocks(guess=[60, 0, 0, 0], sampled=[1, 0, 0, 0])) == set()
    assert _suggested(rules, _rocks(guess=[60, 60, 0, 0], sampled=[1, 0, 0, 0])) == {0}


def test_zero_cost_candidates_are_brave_when_the_bounds_allow():
    text = """{ target(R) : guess(R,V), V >= 60 } 2.
              :~ target(R), dist(R,D). [D@1, R]"""
    rules = compile_rules(text, ROCKSAMPLE)
    ctx = _rocks(guess=[60, 60, 60, 0], dist=[0, 0, 0, 5])
    # three zero-cost candidates, at most two chosen: every one is in some optimum
    assert np.asarray(rules.derived(ctx, xp=np)["target"]).tolist() == [True, True, True, False]
    ctx = _rocks(guess=[60, 60, 60, 0], dist=[0, 2, 2, 5])
    # only rock 0 is free; choosing nothing else is strictly better
    assert np.asarray(rules.derived(ctx, xp=np)["target"]).tolist() == [True, False, False, False]


def test_mask_accepts_leading_batch_axes():
    rules = compile_rules(PAPER, ROCKSAMPLE)
    flat = random_contexts(ROCKSAMPLE, 6, seed=3)
    batched = {k: v.reshape((2, 3) + v.shape[1:]) for k, v in flat.items()}
    out = np.asarray(rules.mask(batched))
    assert out.shape == (2, 3, 9)
    np.testing.assert_array_equal(out.reshape(6, 9), np.asarray(rules.mask(flat, xp=np)))


def test_mask_is_jittable_and_vmappable_and_equals_the_numpy_evaluation():
    rules = compile_rules(PAPER, ROCKSAMPLE)
    ctx = random_contexts(ROCKSAMPLE, 64, seed=4)
    want = rules.mask(ctx, xp=np)
    jitted = jax.jit(jax.vmap(rules.mask))({k: jnp.asarray(v) for k, v in ctx.items()})
    np.testing.assert_array_equal(np.asarray(jitted), want)
    one = jax.jit(rules.mask)({k: jnp.asarray(v[0]) for k, v in ctx.items()})
    assert one.shape == (9,) and one.dtype == jnp.bool_
    np.testing.assert_array_equal(np.asarray(one), want[0])


def test_compiled_rules_are_hashable_so_they_can_be_static_under_jit():
    rules = compile_rules(PAPER, ROCKSAMPLE)
    assert hash(rules) == hash(compile_rules(PAPER, ROCKSAMPLE))


def test_describe_shows_the_array_expression_of_every_rule():
    text = compile_rules(PAPER, ROCKSAMPLE).describe()
    assert "cand[R] |= ~sampled[R] & (dist[R] <= 1)" in text
    assert "cost@2 target[R]" in text and "-guess[R]" in text
    assert "east |= any_{R}(target[R] & (delta_x[R] >= 1))" in text
    assert "mask[5+check]" in text


def test_constants_statics_and_entity_arguments_compile():
    text = """#const hi = 80.
              rock(0..3).
              near(R) :- rock(R), dist(R,D), D + 1 <= 2.
              east :- near(2), guess(2,V), V >= hi.
              check(1) :- sampled(0)."""
    rules = compile_rules(text, ROCKSAMPLE)
    ctx = _rocks(guess=[0, 0, 90, 0], dist=[9, 9, 1, 9], sampled=[1, 0, 0, 0])
    assert _suggested(rules, ctx) == {1, 6}
