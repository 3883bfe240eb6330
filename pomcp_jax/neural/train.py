"""Training a policy network by imitation of the selected trace steps, with optax.

The examples are the learner's (`learn.examples.selected_steps`: the above-mean episodes by
default, the same `fraction` of their steps): inputs the root features of each step, label
the action taken. The loss is the softmax cross-entropy, minimised by AdamW in minibatches;
a held-out share of the episodes stops training once its loss has not improved for
`patience` epochs, and the parameters of the best epoch are kept. Everything is seeded: on
one platform the same data and options give the same parameters.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax

from pomcp_jax.domain import Signature
from pomcp_jax.neural.layout import FeatureLayout, feature_layout, network_inputs, structure
from pomcp_jax.neural.network import Params, init_params, logits


@dataclasses.dataclass(frozen=True)
class TrainOptions:
    """hidden: layer width; learning_rate, weight_decay: AdamW's; batch_size: steps per
    update; max_epochs, patience: early stopping on the held-out loss; held_out: the share
    of episodes held out; seed: initialisation, split and minibatch order. The width is
    24: at most that, the network costs the search little (`network._dense`); on the
    paper's 1000 RockSample training episodes it is as accurate as 64 (77.3 % of held-out
    actions against 75.3 %), on 30..300 of them less (docs/results.md, section 5d)."""

    hidden: int = 24
    learning_rate: float = 3e-3
    weight_decay: float = 1e-4
    batch_size: int = 256
    max_epochs: int = 200
    patience: int = 15
    held_out: float = 0.2
    seed: int = 0

    def __post_init__(self):
        if self.hidden < 1 or self.batch_size < 1 or self.max_epochs < 1 or self.patience < 1:
            raise ValueError("hidden, batch size, epochs and patience must be >= 1")
        if not 0.0 < self.held_out < 1.0:
            raise ValueError(f"held-out share must be in (0, 1), got {self.held_out}")
        if not (self.learning_rate > 0 and self.weight_decay >= 0):
            raise ValueError("learning rate must be > 0 and weight decay >= 0")


def default_options() -> dict:
    """The default training options as JSON: what a sweep's network depends on besides its
    recipe (its cell id and its cached file include them)."""
    return dataclasses.asdict(TrainOptions())


@dataclasses.dataclass(frozen=True)
class TrainedPolicy:
    """params: the best epoch's; layout: the training signature's; info: sizes,
    accuracies (train, held out), epochs run, best epoch and training seconds."""

    params: Params
    layout: FeatureLayout
    info: dict


def fit(features: dict[str, np.ndarray], actions: np.ndarray, layout: FeatureLayout,
        groups: np.ndarray | None = None, options: TrainOptions = TrainOptions()
        ) -> TrainedPolicy:
    """Trains a network of `layout` to predict `actions` (int[S]) from `features`
    (name -> [S, ...] arrays as `Domain.features`, batched).

    `groups` (int[S], e.g. the episode of each step) are held out whole, so that the
    held-out loss measures generalisation to new episodes; None (or fewer than two groups)
    holds out single steps.
    """
    t0 = time.perf_counter()
    actions = np.asarray(actions, np.int32)
    if len(actions) < 2:
        raise ValueError(f"a policy needs at least 2 training steps, got {len(actions)}")
    glob, entities = jax.vmap(lambda f: network_inputs(layout, f))(
        {k: jnp.asarray(v) for k, v in features.items()})
    train, held = _split(len(actions), groups, options)
    net = jax.vmap(lambda p, g, e: logits(p, layout, g, e), in_axes=(None, 0, 0))
    labels = jnp.asarray(actions)

    def loss(params, rows, weights):
        out = net(params, glob[rows], {d: x[rows] for d, x in entities.items()})
        ce = optax.softmax_cross_entropy_with_integer_labels(out, labels[rows])
        return jnp.sum(ce * weights) / jnp.maximum(jnp.sum(weights), 1.0), out

    optimizer = optax.adamw(options.learning_rate, weight_decay=options.weight_decay)
    batch = min(options.batch_size, len(train))
    num_batches = -(-len(train) // batch)
    train_rows = jnp.asarray(train)

    @jax.jit
    def epoch(params, opt_state, key):
        order = jax.random.permutation(key, train_rows)
        pad = num_batches * batch - len(train)
        rows = jnp.concatenate([order, order[:pad]]).reshape(num_batches, batch)
        weights = (jnp.arange(num_batches * batch) < len(train)).astype(jnp.float32)

        def update(carry, xs):
            params, opt_state = carry
            grads = jax.grad(lambda p: loss(p, *xs)[0])(params)
            updates, opt_state = optimizer.update(grads, opt_state, params)
            return (optax.apply_updates(params, updates), opt_state), None

        (params, opt_state), _ = jax.lax.scan(
            update, (params, opt_state), (rows, weights.reshape(num_batches, batch)))
        return params, opt_state

    @jax.jit
    def evaluate(params, rows):
        value, out = loss(params, rows, jnp.ones(rows.shape, jnp.float32))
        return value, jnp.mean(jnp.argmax(out, axis=-1) == labels[rows])

    key = jax.random.key(options.seed)
    params = init_params(jax.random.fold_in(key, 0), layout, options.hidden)
    opt_state = optimizer.init(params)
    held_rows = jnp.asarray(held)
    best = (np.inf, params, 0)
    epochs = 0
    for epochs in range(1, options.max_epochs + 1):
        params, opt_state = epoch(params, opt_state, jax.random.fold_in(key, epochs))
        held_loss = float(evaluate(params, held_rows)[0])
        if held_loss < best[0]:
            best = (held_loss, params, epochs)
        elif epochs - best[2] >= options.patience:
            break
    held_loss, params, best_epoch = best
    info = {"train_steps": len(train), "held_out_steps": len(held), "epochs": epochs,
            "best_epoch": best_epoch, "held_out_loss": held_loss,
            "train_accuracy": float(evaluate(params, train_rows)[1]),
            "held_out_accuracy": float(evaluate(params, held_rows)[1]),
            "seconds": time.perf_counter() - t0}
    return TrainedPolicy(params, layout, info)


def _split(n: int, groups: np.ndarray | None, options: TrainOptions
           ) -> tuple[np.ndarray, np.ndarray]:
    """(train rows, held-out rows): a seeded `held_out` share of the groups (at least one),
    or of the rows when there are fewer than two groups."""
    groups = np.arange(n) if groups is None else np.asarray(groups)
    names = np.unique(groups)
    if len(names) < 2:
        groups, names = np.arange(n), np.arange(n)
    names = np.random.default_rng(options.seed).permutation(names)
    held_names = names[:max(1, round(options.held_out * len(names)))]
    held = np.isin(groups, held_names)
    return np.flatnonzero(~held), np.flatnonzero(held)


def train_policy(traces, signature: Signature, num_actions: int, select: str = "above-mean",
                 quantile: float | None = None, fraction: float = 1.0, seed: int = 0,
                 options: TrainOptions = TrainOptions()) -> TrainedPolicy:
    """A network trained on the steps the rule learner gets from `traces` (a path or
    `Traces`; `select`, `quantile`, `fraction`, `seed` as `learn_rules`), each selected
    episode held out or trained on whole. `info` adds the selection's."""
    from pomcp_jax.learn.examples import selected_steps
    from pomcp_jax.traces import Traces, load_traces

    if not isinstance(traces, Traces):
        traces = load_traces(traces)
    selection = selected_steps(traces, select, quantile, fraction, seed)
    chosen, steps = selection.chosen, selection.steps
    features = {p.name: np.asarray(chosen.features[p.name])[steps]
                for p in signature.features}
    trained = fit(features, chosen.steps["action"][steps],
                  feature_layout(signature, num_actions), chosen.steps["episode"][steps],
                  options)
    return dataclasses.replace(trained, info={**selection.info, **trained.info})


def policy_meta(trained: TrainedPolicy, traces_meta: dict, signature: Signature,
                options: TrainOptions) -> dict:
    """The `meta.json` of a policy file (`policy_file`) for a network trained on traces
    whose metadata is `traces_meta`."""
    from pomcp_jax.evaluate import versions

    return {"domain": traces_meta["domain"], "domain_params": traces_meta["domain_params"],
            "signature": traces_meta["signature"], "structure": structure(signature),
            "scales": trained.layout.scales, "hidden": options.hidden,
            "training": {**trained.info, "options": dataclasses.asdict(options),
                         "versions": versions()}}


def train_policy_file(traces_path: str, out: str, select: str = "above-mean",
                      quantile: float | None = None, fraction: float = 1.0, seed: int = 0,
                      options: TrainOptions = TrainOptions(), domain_name: str | None = None
                      ) -> TrainedPolicy:
    """`train_policy` on the trace file at `traces_path` (its own domain, or `domain_name`
    for a plugin's), written to the policy file `out` (`policy_file`)."""
    from pomcp_jax.neural.policy_file import save_policy
    from pomcp_jax.traces import domain_of, load_traces

    traces = load_traces(traces_path)
    domain = domain_of(traces, domain_name)
    trained = train_policy(traces, domain.signature, domain.num_actions, select, quantile,
                           fraction, seed, options)
    meta = policy_meta(trained, traces.meta, domain.signature, options)
    meta["training"]["traces"] = traces_path
    save_policy(out, trained.params, meta)
    return trained
