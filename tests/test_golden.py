"""Golden values: the planner's output on fixed seeds, pinned bit for bit, and the PRNG streams.

Several constructs exist only to keep XLA's output identical across rewrites (`episode._once`,
the never-true `after_expansion` read in `search.simulate`, `tree._return_at`), and the docs
quote returns as exact figures. These tests pin, per domain, a digest of one search's tree
arrays and a few whole episodes (actions, discounted returns, the `run` line's mean ± std), so
any change that alters a tree fails here. A tree digest is split in two: `structure` (the
integer arrays and the visit counts) and `values` (the return sums' float32 bits). A change
of `values` alone means the arithmetic moved in the last bits (another order of operations,
another XLA or CPU) while every decision stayed the same; a change of `structure` means the
search itself changed. The expected values were recorded with XLA:CPU (jax 0.10.2, x86-64):
where a deliberate change moves them, record the new ones and say why in the commit.

The PRNG tests check what the planner relies on from `pomcp_jax.rng`: the keys it derives
with `fold_in` (one per simulation, real step, episode, instance and search depth) and
`split` (sibling keys of one step) give uniform draws, and sibling, parent/child and
consecutive streams are uncorrelated.
"""

from __future__ import annotations

import hashlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

import domains
from pomcp_jax import PlannerConfig, RulePrior, evaluate, rng
from pomcp_jax.search import search

ROCKS = domains.make("rocksample", layout="paper-12x4")
BATTERY = domains.make("battery")
TIGER = domains.make("tiger")
STRUCTURE = ("children", "node_visits", "visits", "prior_mask", "num_nodes")


def _digest(tree, fields) -> str:
    h = hashlib.sha256()
    for name in fields:
        x = np.asarray(getattr(tree, name))
        h.update(f"{name}:{x.dtype}:{x.shape}".encode())
        h.update(x.tobytes())
    return h.hexdigest()[:16]


def _root_tree(domain, config, seed: int = 0):
    """One search from the initial belief of `domain.sample_instance(key(seed))`."""
    config = config.validate(domain)
    key = rng.key(seed)
    instance = domain.sample_instance(key)
    state = domain.sample_state(rng.fold_in(key, 1), instance)
    particles = domain.initial_belief(rng.fold_in(key, 2), instance, config.num_particles)
    summary = domain.summary_from_particles(particles, domain.initial_summary(instance),
                                            instance)
    return jax.jit(lambda k: search(k, domain, config, instance, particles, state, summary))(
        rng.fold_in(key, 3))


def _rules(domain, path):
    # verified against clingo in test_asp_verify; here only the planner's use of it counts
    return RulePrior.from_file(path, domain.signature, domain.num_actions, verify=False)


# name -> (domain, config factory, structure digest, values digest), 512 simulations each.
# The rule prior's path (node summaries, masks, PUCT) and Tiger's preferred rollouts; legal
# knowledge is pinned by the episodes below, whose every step searches a tree.
TREES = {
    "rocksample-rules": (ROCKS, lambda: PlannerConfig(
        num_simulations=512, tree_knowledge="rules",
        rules=_rules(ROCKS, "rules/rocksample_paper.lp")),
        "35ace64df0360e5e", "a53bf85dd38f1674"),
    "battery-rules": (BATTERY, lambda: PlannerConfig(
        num_simulations=512, tree_knowledge="rules",
        rules=_rules(BATTERY, "rules/battery_paper.lp")),
        "260ebf10a2c74891", "946b35b0e7d4b019"),
    "tiger-preferred-rollouts": (TIGER, lambda: PlannerConfig(
        num_simulations=512, rollout_knowledge="preferred"),
        "aab67344aa8acec0", "12e3222b730b39b7"),
}


@pytest.mark.parametrize("name", TREES)
def test_one_search_gives_the_pinned_tree(name):
    domain, make_config, structure, values = TREES[name]
    tree = _root_tree(domain, make_config())
    assert int(tree.num_nodes) == 513
    assert _digest(tree, STRUCTURE) == structure, "the search's decisions changed"
    assert _digest(tree, ("return_sum",)) == values, "the return sums changed in their bits"


# name -> (domain, simulations, actions per episode as digit strings, discounted returns,
# the `pomcp-jax run` line's "mean ± std"); seed 0, the CLI's default knowledge
EPISODES = {
    "rocksample": (ROCKS, 256, [
        "13882007200177171318635334270060678808666762071112101771111111",
        "1252742235802680512815515661145000411211111",
        ("76567800462072822214100383666812868306613130861220863208061631082188013801206312"
         "111111111"),
        "285172400030410312111186381812111111",
    ], ["3.2115574", "12.9052305", "10.517304", "14.415351"], "10.262 ± 4.967"),
    "battery": (BATTERY, 128, [
        "1011001011210010110111211112111001220111121011111001111",
        "0011100112111121100102111121101111011211211011101111",
    ], ["77.19999", "77.49999"], "77.350 ± 0.212"),
    "tiger": (TIGER, 128, [
        ("00000020010000010000100020000000100000000020001000000100000000010001000002000000"
         "010001000"),
        ("02000002000000200000000200000000000001000001000000001000100000001002000020000010"
         "000000010"),
    ], ["14.0114975", "12.700747"], "13.356 ± 0.927"),
}


@pytest.mark.parametrize("name", EPISODES)
def test_seed_0_episodes_give_the_pinned_actions_and_returns(name):
    """`pomcp-jax run --domain NAME [--layout paper-12x4] --sims S --episodes E --seed 0`;
    for RockSample: --sims 256 --episodes 4 prints 10.262 ± 4.967."""
    domain, sims, actions, returns, line = EPISODES[name]
    config = PlannerConfig(num_simulations=sims,
                           rollout_knowledge=getattr(domain, "rollout_knowledge", "legal"))
    run = evaluate(domain, config, seed=0, episodes=len(actions), workers=1, progress=False)
    r = run.results
    assert ["".join(map(str, r.actions[e, :r.steps[e]])) for e in range(len(actions))] \
        == actions
    np.testing.assert_array_equal(r.discounted_return, np.float32(returns))
    s = run.summary()
    assert f"{s['discounted_return_mean']:.3f} ± {s['discounted_return_std']:.3f}" == line


# ---- the PRNG ---------------------------------------------------------------------------

N = 1 << 15  # draws per stream
BINS = 64
P_MIN = 1e-4  # a sound mixer passes with a wide margin; a broken one fails by far


@jax.jit
def _streams(key):
    """float32[N] uniform draws of the streams the planner derives from one key:
    simulation i's key (`search`: fold_in(key, i)) and its (pick, tree, rollout) siblings
    (split(., 3)); a real step's (search, act, step, update) keys (`episode.run_episode`:
    split(fold_in(run, t), 4)), whose first two are also the (choice, transition) keys of
    depth t (`search._step_keys`: split(fold_in(key, depth)); `split(k, n)[j]` does not
    depend on n); and one key's own counter stream (`rng.uniform(key, [N])`)."""
    i = jnp.arange(N, dtype=jnp.uint32)
    folded = jax.vmap(rng.fold_in, in_axes=(None, 0))(key, i)
    siblings = jax.vmap(lambda k: jax.vmap(rng.uniform)(rng.split(k, 3)))(folded)
    steps = jax.vmap(lambda k: jax.vmap(rng.uniform)(rng.split(k, 4)))(folded)
    return {"fold_in": jax.vmap(rng.uniform)(folded), "pick": siblings[:, 0],
            "tree": siblings[:, 1], "rollout": siblings[:, 2], "search": steps[:, 0],
            "act": steps[:, 1], "step": steps[:, 2], "update": steps[:, 3],
            "counter": rng.uniform(key, (N,))}


@pytest.fixture(scope="module")
def streams():
    return {k: np.asarray(v, np.float64) for k, v in _streams(rng.key(2024)).items()}


def test_every_derived_stream_is_uniform(streams):
    for name, u in streams.items():
        assert u.min() >= 0.0 and u.max() < 1.0
        counts = np.bincount((u * BINS).astype(int), minlength=BINS)
        assert stats.chisquare(counts).pvalue > P_MIN, name


def test_sibling_and_parent_streams_are_independent(streams):
    steps = ("search", "act", "step", "update")
    pairs = [("pick", "tree"), ("pick", "rollout"), ("tree", "rollout"),
             *[(a, b) for j, a in enumerate(steps) for b in steps[j + 1:]],
             ("fold_in", "pick"), ("fold_in", "search"), ("counter", "fold_in")]
    for a, b in pairs:
        assert abs(np.corrcoef(streams[a], streams[b])[0, 1]) < 4.5 / np.sqrt(N), (a, b)
        joint = np.histogram2d(streams[a], streams[b], bins=8, range=[[0, 1], [0, 1]])[0]
        assert stats.chisquare(joint.ravel()).pvalue > P_MIN, (a, b)


def test_consecutive_keys_and_counters_are_uncorrelated(streams):
    for name, u in streams.items():
        for lag in (1, 2, 32):
            r = np.corrcoef(u[:-lag], u[lag:])[0, 1]
            assert abs(r) < 4.5 / np.sqrt(N), (name, lag)


def test_every_bit_is_balanced_and_seeds_give_uniform_keys():
    words = np.asarray(rng.bits(rng.key(7), (N,)))
    ones = (words[:, None] >> np.arange(32, dtype=np.uint32)) & 1
    assert np.all(np.abs(ones.mean(0) - 0.5) < 4.5 * 0.5 / np.sqrt(N))
    # the run seeds 0..N-1 (`rng.key`) and episode indices (`episode_key` = fold_in)
    seeds = jax.jit(jax.vmap(lambda s: rng.uniform(rng.key(s))))(jnp.arange(N))
    counts = np.bincount((np.asarray(seeds) * BINS).astype(int), minlength=BINS)
    assert stats.chisquare(counts).pvalue > P_MIN
    u = np.asarray(seeds, np.float64)
    assert abs(np.corrcoef(u[:-1], u[1:])[0, 1]) < 4.5 / np.sqrt(N)
