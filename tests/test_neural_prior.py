"""The policy network prior: it learns a planted policy, round-trips through its file,
steers the tree as each prior form says, and bad policy files are refused in one line."""

from __future__ import annotations

import functools
import json
import pickle

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import domains
from pomcp_jax import rng
from pomcp_jax.action_selection import puct
from pomcp_jax.cli import main
from pomcp_jax.config import PlannerConfig, RulePrior
from pomcp_jax.neural import (
    PolicyPrior,
    TrainOptions,
    feature_layout,
    fit,
    load_policy,
    policy_meta,
    save_policy,
)
from pomcp_jax.neural.network import init_params
from pomcp_jax.search import search
from pomcp_jax.traces import FORMAT, VERSION, Traces, domain_meta, save_traces
from pomcp_jax.tree import add_root, empty_tree

SMALL = domains.make("rocksample", size=7, rocks=4)
PAPER = domains.make("rocksample", layout="paper-12x4")
SAMPLE, EAST, NORTH, CHECK = 4, 1, 0, 5


def planted(n: int, seed: int, m: int = 4) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Random RockSample contexts and the action of a known decision list on the nearest
    unsampled rock: sample it when on it and its guess is >= 60, go north when its guess is
    >= 60, check it when its guess is 20 to 50, else east (and east when all are sampled)."""
    r = np.random.default_rng(seed)
    guess = r.choice([0, 20, 40, 50, 50, 60, 80, 100], (n, m))
    dist = np.stack([r.permutation(8)[:m] for _ in range(n)])  # distinct: one nearest rock
    sampled = r.random((n, m)) < 0.25
    near = np.argmin(np.where(sampled, 99, dist), 1)
    done = sampled.all(1)
    g, d = guess[np.arange(n), near], dist[np.arange(n), near]
    action = np.where(done, EAST, np.where((d == 0) & (g >= 60), SAMPLE, np.where(
        g >= 60, NORTH, np.where(g >= 20, CHECK + near, EAST))))
    noise = lambda: r.random((n, m)) < 0.3
    features = {"guess": guess, "dist": dist, "delta_x": r.integers(-6, 7, (n, m)),
                "delta_y": r.integers(-6, 7, (n, m)),
                "min_dist": (np.arange(m) == near[:, None]) & ~done[:, None],
                "max_dist": noise(), "best_guess": noise(), "worst_guess": noise(),
                "sampled": sampled, "num_sampled": sampled.sum(1) * 25}
    return features, action


def _policy_file(tmp_path, params=None, name="policy.npz", domain=SMALL):
    layout = feature_layout(domain.signature, domain.num_actions)
    if params is None:
        params = jax.jit(init_params, static_argnums=(1, 2))(jax.random.key(3), layout, 16)
    trained = type("T", (), {"layout": layout, "info": {}})
    meta = policy_meta(trained, domain_meta(domain), domain.signature, TrainOptions(hidden=16))
    path = str(tmp_path / name)
    save_policy(path, params, meta)
    return path, params, layout


def test_network_learns_a_planted_policy():
    features, actions = planted(1000, seed=0)
    layout = feature_layout(SMALL.signature, SMALL.num_actions)
    trained = fit(features, actions, layout, options=TrainOptions(
        hidden=32, learning_rate=2e-2, batch_size=100, max_epochs=30))
    assert trained.info["held_out_accuracy"] >= 0.95, trained.info


def test_saved_policy_loads_with_the_same_logits_and_plans_other_grid_sizes(tmp_path):
    path, params, layout = _policy_file(tmp_path)
    features, _ = planted(20, seed=1)
    loaded, loaded_layout, meta = load_policy(path, "rocksample", SMALL.signature,
                                              SMALL.num_actions)
    assert meta["hidden"] == 16 and loaded_layout == layout
    batched = lambda prior: jax.jit(jax.vmap(prior.logits))(features)
    np.testing.assert_array_equal(batched(PolicyPrior(loaded, loaded_layout)),
                                  batched(PolicyPrior(params, layout)))
    # the same file plans 12 x 12 (wider distances, same four rocks) and 24 x 24 x 6 rocks
    for other in (PAPER, domains.make("rocksample", size=24, rocks=6)):
        far = PolicyPrior.from_file(path, "rocksample", other.signature, other.num_actions)
        instance, state, summary = _root(other)
        assert _logits_shape(far, other, summary, state, instance) == (other.num_actions,)
    # worker processes rebuild it from its recipe: the same memoized object
    again = PolicyPrior.from_file(path, "rocksample", SMALL.signature, SMALL.num_actions)
    assert pickle.loads(pickle.dumps(again)) is again


def _logits_shape(prior, domain, *root) -> tuple[int, ...]:
    return jax.eval_shape(lambda *r: prior.logits(domain.features(*r)), *root).shape


def _root(domain, seed=0):
    """(instance, state, summary) of the first real step of `seed`."""
    @jax.jit
    def root(key):
        instance = domain.sample_instance(key)
        state = domain.sample_state(rng.fold_in(key, 1), instance)
        return instance, state, domain.initial_summary(instance)
    return root(rng.key(seed))


def _search(domain, config, seed=0):
    config = config.validate(domain)
    instance, state, summary = _root(domain, seed)
    particles = domain.initial_belief(rng.fold_in(rng.key(seed), 2), instance,
                                      config.num_particles)
    return jax.jit(lambda k: search(k, domain, config, instance, particles, state, summary))(
        rng.key(7))


def test_visits_form_policy_tree_equals_the_rule_prior_of_its_suggested_set(tmp_path):
    path, _, _ = _policy_file(tmp_path, domain=PAPER)
    policy = PolicyPrior.from_file(path, "rocksample", PAPER.signature, PAPER.num_actions,
                                   top=2)
    instance, state, summary = _root(PAPER)
    legal = PAPER.legal_actions(state, instance)
    probs = policy.probabilities(PAPER.features(summary, state, instance), legal)
    root_set = policy.suggested(probs, legal)
    assert int(root_set.sum()) == 2 and not bool((root_set & ~legal).any())
    # the two most probable legal actions
    assert set(np.flatnonzero(root_set)) == set(np.argsort(-np.asarray(probs))[:2])
    same = RulePrior(lambda f: root_set, "the policy's root set")
    base = PlannerConfig(num_simulations=200, prior_form="visits", prior_depth=0)
    by_policy = _search(PAPER, base.__class__(**{**base.__dict__, "tree_knowledge": "policy",
                                                 "policy": policy}))
    by_rules = _search(PAPER, base.__class__(**{**base.__dict__, "tree_knowledge": "rules",
                                                "rules": same}))
    for field in ("visits", "return_sum", "children", "prior_mask", "node_visits"):
        np.testing.assert_array_equal(getattr(by_policy, field), getattr(by_rules, field))
    assert by_policy.prior_probs is None  # a set-only form keeps no distribution


def test_puct_form_keeps_the_softmax_on_every_node_in_scope(tmp_path):
    path, _, _ = _policy_file(tmp_path, domain=PAPER)
    policy = PolicyPrior.from_file(path, "rocksample", PAPER.signature, PAPER.num_actions)
    tree = _search(PAPER, PlannerConfig(num_simulations=200, tree_knowledge="policy",
                                        policy=policy, prior_depth=1))
    instance, state, summary = _root(PAPER)
    legal = PAPER.legal_actions(state, instance)
    np.testing.assert_allclose(
        tree.prior_probs[0],
        policy.probabilities(PAPER.features(summary, state, instance), legal), rtol=1e-6)
    used = int(tree.num_nodes)
    children = np.asarray(tree.children)
    depth = np.zeros(used, int)
    for node in range(used):
        kids = children[node][children[node] >= 0]
        depth[kids] = depth[node] + 1
    assert (depth > 1).any()
    # the network is evaluated in scope only: a softmax at depths 0 and 1, nothing deeper
    sums = np.asarray(tree.prior_probs[:used]).sum(1)
    np.testing.assert_allclose(sums[depth <= 1], 1.0, rtol=1e-5)
    assert (sums[depth > 1] == 0).all()
    # top 1 marks the scope: one suggested action at depths 0 and 1, none deeper
    marked = np.asarray(tree.prior_mask[:used]).sum(1)
    assert set(marked[depth <= 1]) == {1} and set(marked[depth > 1]) <= {0}


def test_puct_bonus_reads_the_policy_distribution():
    # Q = (1, 1.5), N(ha) = (4, 4), N(h) = 8, pi = (p, 1 - p): scores Q + c * pi * 3 / 5 tie
    # where c * 3/5 * (2p - 1) = 0.5; the rules' weight plays no part.
    p = 0.9
    tree = add_root(empty_tree(2, 2, 1, with_probs=True), jnp.array([True, False]), 0.0,
                    0.0, jnp.array([p, 1 - p]))
    tree = tree.replace(visits=tree.visits.at[0].set(jnp.array([4.0, 4.0])),
                        return_sum=tree.return_sum.at[0].set(jnp.array([4.0, 6.0])),
                        node_visits=tree.node_visits.at[0].set(8))
    c_equal = 0.5 / (0.6 * (2 * p - 1))
    for weight in (0.0, 10.0):
        picks = [int(puct(rng.key(0), tree, 0, jnp.ones(2, bool), c, weight))
                 for c in (0.9 * c_equal, 1.1 * c_equal)]
        assert picks == [1, 0]


def test_threshold_suggests_the_actions_above_it():
    layout = feature_layout(SMALL.signature, SMALL.num_actions)
    shapes = jax.eval_shape(lambda: init_params(jax.random.key(0), layout, 8))
    params = jax.tree_util.tree_map(lambda x: np.zeros(x.shape, x.dtype), shapes)
    prior = PolicyPrior(params, layout, threshold=0.3)
    probs = jnp.array([0.05, 0.35, 0.3, 0.0, 0.1, 0.2, 0.0, 0.0, 0.0])
    legal = jnp.array([True, True, False, True, True, True, True, True, True])
    assert np.flatnonzero(prior.suggested(probs, legal)).tolist() == [1]


def _corrupt_meta(path, out, **changes):
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(arrays["meta.json"].tobytes().decode())
    meta.update(changes)
    arrays["meta.json"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    np.savez(out, **arrays)
    return str(out)


@pytest.mark.parametrize("case, message", [
    ("missing", "does not exist"),
    ("text", "corrupt or truncated"),
    ("trace", "format is 'pomcp-jax-trace'"),
    ("version", "format version 99 is not supported"),
    ("domain", "a policy for 'battery', not 'rocksample'"),
    ("structure", "features or actions differ"),
    ("params", "has shape"),
])
def test_bad_policy_files_are_refused_in_one_line(tmp_path, capsys, case, message):
    good, _, _ = _policy_file(tmp_path)
    bad = str(tmp_path / "bad.npz")
    if case == "text":
        with open(bad, "w") as f:
            f.write("not a zip")
    elif case == "trace":
        np.savez(bad, **{"meta.json": np.frombuffer(json.dumps(
            {"format": FORMAT, "version": VERSION}).encode(), np.uint8)})
    elif case == "version":
        _corrupt_meta(good, bad, version=99)
    elif case == "domain":
        _corrupt_meta(good, bad, domain="battery")
    elif case == "structure":
        _corrupt_meta(good, bad, structure={"features": [], "actions": []})
    elif case == "params":
        _corrupt_meta(good, bad, hidden=8)
    with pytest.raises(ValueError, match=message) as error:
        PolicyPrior.from_file(bad, "rocksample", SMALL.signature, SMALL.num_actions)
    assert "\n" not in str(error.value) and bad in str(error.value)
    code = main(["run", "--domain", "rocksample", "--size", "7", "--rocks", "4", "--sims",
                 "8", "--episodes", "1", "--tree-knowledge", "policy", "--policy", bad])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and message in err


def test_policy_needs_its_tree_knowledge(tmp_path, capsys):
    good, _, _ = _policy_file(tmp_path)
    assert main(["run", "--domain", "rocksample", "--size", "7", "--rocks", "4",
                 "--policy", good]) == 2
    assert "--policy needs --tree-knowledge policy" in capsys.readouterr().err


def test_train_policy_command_writes_a_policy_of_the_selected_steps(tmp_path, capsys):
    features, actions = planted(300, seed=2)
    episodes = 10
    returns = np.arange(episodes, dtype=np.float64)
    meta = {"format": FORMAT, "version": VERSION, **domain_meta(SMALL), "runs": [{}]}
    traces = Traces(
        meta, {"run": np.zeros(episodes, np.int32), "index": np.arange(episodes, dtype=np.int32),
               "discounted_return": returns, "undiscounted_return": returns,
               "steps": np.full(episodes, 30, np.int32)},
        {"episode": np.repeat(np.arange(episodes, dtype=np.int32), 30),
         "t": np.tile(np.arange(30, dtype=np.int32), episodes),
         "action": actions.astype(np.int32), "observation": np.zeros(300, np.int32),
         "reward": np.zeros(300, np.float32)}, features, {})
    save_traces(traces, tmp_path / "t.npz")
    out = str(tmp_path / "p.npz")
    assert main(["train-policy", "--traces", str(tmp_path / "t.npz"), "--out", out,
                 "--epochs", "2", "--hidden", "8"]) == 0
    assert "kept 5 (above-mean), 150 steps" in capsys.readouterr().out
    _, _, meta = load_policy(out, "rocksample", SMALL.signature, SMALL.num_actions)
    assert meta["training"]["steps"] == 150 and meta["training"]["epochs"] <= 2


SWEEP = """
[sweep]
name = "p"
[domain]
name = "rocksample"
size = 7
rocks = 4
[planner]
sims = 16
[run]
episodes = 1
[rules]
paper = "rules/rocksample_paper.lp"
learned = {{ traces = {{ sims = 16, episodes = 2 }}, learn = {{ select = "below_mean" }} }}
[grid]
seed = [0]
knowledge = [{knowledge}]
"""


def test_sweep_policy_knowledge_trains_on_a_learned_rule_sets_recipe(tmp_path):
    from pomcp_jax import sweep as sweeps

    path = tmp_path / "p.toml"
    path.write_text(SWEEP.format(knowledge='"rules:learned", "policy:learned"'))
    cells = sweeps.load(str(path)).cells()
    assert [(c.settings["knowledge"], c.settings["rules"]) for c in cells] == [
        ("rules:learned", "learned"), ("policy:learned", "learned")]
    assert cells[0].id != cells[1].id
    path.write_text(SWEEP.format(knowledge='"policy:paper"'))
    with pytest.raises(ValueError, match="needs a learned rule set"):
        sweeps.load(str(path))


def test_a_policy_cell_and_its_network_file_depend_on_the_training_options(tmp_path,
                                                                           monkeypatch):
    """A network trained another way is another cell and another cached file (a changed
    default width must not resume a results file measured with the old one); rule cells
    are untouched."""
    import dataclasses

    from pomcp_jax import sweep as sweeps
    from pomcp_jax.neural import train
    from pomcp_jax.sweep import cache

    path = tmp_path / "p.toml"
    path.write_text(SWEEP.format(knowledge='"rules:learned", "policy:learned"'))
    made = []
    monkeypatch.setattr(cache, "made", lambda workdir, folder, name: made.append(name) or name)
    recipe = sweeps.load(str(path)).rules["learned"].recipe

    def ids_and_file():
        cells = sweeps.load(str(path)).cells()
        cache.learned_rules(recipe, "rocksample", {}, str(tmp_path / "w"), 1, "policy")
        return [c.id for c in cells], made[-1]

    (rules, policy), file = ids_and_file()
    monkeypatch.setattr(train, "TrainOptions", functools.partial(train.TrainOptions, hidden=7))
    assert dataclasses.asdict(train.TrainOptions())["hidden"] == 7
    (rules2, policy2), file2 = ids_and_file()
    assert rules2 == rules and policy2 != policy and file2 != file
