"""The policy network: features -> action logits, a plain JAX MLP over pooled entities.

Each entity domain has a shared encoder (an MLP applied to every entity's inputs); its
outputs are pooled by mean and max, which do not depend on the number of entities. The
pooled encodings and the global inputs make the context, encoded by another MLP. A fixed
action's logit is a linear read of the context; an offset action's logit for entity e is a
linear read of (entity e's encoding, the context). Parameters are a pytree of float32
arrays: {"entity": {domain: [layer]}, "context": [layer], "fixed": layer,
"entity_heads": [layer per offset atom]}, a layer being {"w": [in, out], "b": [out]}.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from pomcp_jax.neural.layout import FeatureLayout

Params = dict


def init_params(key: jax.Array, layout: FeatureLayout, hidden: int) -> Params:
    """Glorot-uniform weights and zero biases for `layout`, layers `hidden` wide (the
    default width is `train.TrainOptions.hidden`); key: a jax.random key."""
    keys = iter(jax.random.split(key, 64))
    width = {d: len(cols) for d, cols in layout.entity_inputs}

    def layer(n_in: int, n_out: int) -> dict:
        limit = np.sqrt(6.0 / (n_in + n_out))
        w = jax.random.uniform(next(keys), (n_in, n_out), jnp.float32, -limit, limit)
        return {"w": w, "b": jnp.zeros((n_out,), jnp.float32)}

    context_in = len(layout.global_inputs) + 2 * hidden * len(layout.entity_inputs)
    return {
        "entity": {d: [layer(width[d], hidden), layer(hidden, hidden)] for d in width},
        "context": [layer(context_in, hidden), layer(hidden, hidden)],
        "fixed": layer(hidden, len(layout.fixed_actions)),
        "entity_heads": [layer(2 * hidden, 1) for _ in layout.entity_actions],
    }


def logits(params: Params, layout: FeatureLayout, glob: jax.Array,
           entities: dict[str, jax.Array]) -> jax.Array:
    """float32[A] action logits of one context (the inputs of `layout.network_inputs`)."""
    encoded = {d: _mlp(params["entity"][d], x) for d, x in entities.items()}  # [M_d, H]
    pooled = [p for d, _ in layout.entity_inputs
              for p in (encoded[d].mean(axis=0), encoded[d].max(axis=0))]
    context = _mlp(params["context"], jnp.concatenate([glob, *pooled]))  # [H]
    parts = [_dense(params["fixed"], context)]
    for (d, _), head in zip(layout.entity_actions, params["entity_heads"]):
        h = encoded[d]
        both = jnp.concatenate([h, jnp.broadcast_to(context, h.shape)], axis=-1)
        parts.append(_dense(head, both)[:, 0])
    emitted = jnp.concatenate(parts)
    # logit i of `emitted` is action order[i]; gather each action's logit back
    return emitted[np.argsort(layout.action_order)]


def _dense(layer: dict, x: jax.Array) -> jax.Array:
    """x [..., in] -> [..., out] as a broadcast product and a sum, not a dot: inside the
    search XLA:CPU fuses these into the simulation loop, while a dot is a library call that
    keeps the loop from compiling into one function (`xla_flags`, which also keeps large
    sums out of a library): at 2^12 on RockSample the network prior costs 2.6x plain POMCP
    with dots and 1.3x like this at width 24, growing smoothly with the width (1.8x at 64;
    `benchmarks/policy.py`, docs/results.md 5d)."""
    return (x[..., :, None] * layer["w"]).sum(axis=-2) + layer["b"]


def _mlp(layers: list[dict], x: jax.Array) -> jax.Array:
    """ReLU after every layer: the encodings are features the heads read linearly."""
    for layer in layers:
        x = jax.nn.relu(_dense(layer, x))
    return x
