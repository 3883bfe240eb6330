"""How a domain's discretized features become the inputs and outputs of a policy network.

The network sees exactly what the rules see: the feature atoms of `Domain.features`. A
predicate over one entity domain (`guess(R,V)`, `sampled(R)`) is a column of that domain's
per-entity inputs, `float32[M, F]`; a 0-ary predicate (`num_sampled(N)`, `at_station`) is a
global input. A functional value is divided by a scale fixed at training time (the largest
|value| of its range in the training signature), so that a network trained on N = 12 reads a
distance of 30 at N = 24 as 30, beyond what it saw, just as a rule's threshold does; booleans
are 0 or 1. Actions split the same way: an offset action atom (`check(R)` -> 5 + R) gets one
logit per entity from that entity's encoding, every other action one logit from the pooled
context. Nothing depends on the number of entities, so one network plans any number of rocks.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from pomcp_jax.domain import Features, Signature


@dataclasses.dataclass(frozen=True)
class FeatureLayout:
    """The inputs and action slots of a policy network for one signature.

    Attributes:
      global_inputs: (predicate, scale) of the 0-ary predicates, in signature order.
      entity_inputs: (entity domain, ((predicate, scale), ...)) per entity domain that has
        per-entity predicates or offset actions.
      fixed_actions: the action indices that get one logit from the pooled context.
      entity_actions: (entity domain, first action index) of each offset action atom; entity
        e of that domain is action first + e.
      sizes: (entity domain, number of entities) of the signature it was built for.
      num_actions: A.
    """

    global_inputs: tuple[tuple[str, float], ...]
    entity_inputs: tuple[tuple[str, tuple[tuple[str, float], ...]], ...]
    fixed_actions: tuple[int, ...]
    entity_actions: tuple[tuple[str, int], ...]
    sizes: tuple[tuple[str, int], ...]
    num_actions: int

    @property
    def scales(self) -> dict[str, float]:
        """predicate -> the divisor of its inputs (what a policy file stores)."""
        return dict(self.global_inputs) | {n: s for _, cols in self.entity_inputs
                                           for n, s in cols}

    @property
    def action_order(self) -> np.ndarray:
        """int64[A]: the action index of each logit, in the order the network emits them
        (fixed actions, then each offset atom's entities)."""
        sizes = dict(self.sizes)
        order = list(self.fixed_actions)
        for entity, first in self.entity_actions:
            order += [first + e for e in range(sizes[entity])]
        return np.asarray(order)


def feature_scales(signature: Signature) -> dict[str, float]:
    """predicate -> the divisor of its values (1 for booleans): the largest |value| of its
    range in `signature`, so inputs of the training instances lie in [-1, 1]."""
    out = {}
    for p in signature.features:
        values = signature.value_range(p.value) if p.value is not None else (1,)
        out[p.name] = float(max(1, *(abs(v) for v in values)))
    return out


def structure(signature: Signature) -> dict:
    """The JSON view of what a network depends on in a signature: predicates and action
    atoms, without entity counts or value ranges (those may change between training and
    planning, as N does in the transfer study)."""
    return {"features": [[p.name, list(p.args), p.value] for p in signature.features],
            "actions": [[a.name, a.action, list(a.args), a.offset_arg]
                        for a in signature.actions]}


def feature_layout(signature: Signature, num_actions: int,
                   scales: dict[str, float] | None = None) -> FeatureLayout:
    """The layout of `signature` (`scales` from the policy file, else `feature_scales`).

    Raises ValueError for predicates over more than one entity, or actions the atoms do not
    cover exactly once.
    """
    scales = feature_scales(signature) if scales is None else scales
    sizes = dict(signature.entities)
    global_inputs, per_entity = [], {}
    for p in signature.features:
        if len(p.args) > 1:
            raise ValueError(f"policy networks read predicates of at most one entity "
                             f"argument; {p.name} has {len(p.args)}")
        if p.args:
            per_entity.setdefault(p.args[0], []).append((p.name, scales[p.name]))
        else:
            global_inputs.append((p.name, scales[p.name]))
    fixed = sorted({a.action for a in signature.actions if not a.offset_arg})
    offsets = [(a.args[0], a.action) for a in signature.actions if a.offset_arg]
    for entity, _ in offsets:
        per_entity.setdefault(entity, [])
    layout = FeatureLayout(tuple(global_inputs),
                           tuple((d, tuple(cols)) for d, cols in per_entity.items()),
                           tuple(fixed), tuple(offsets),
                           tuple((d, sizes[d]) for d in per_entity), num_actions)
    if sorted(layout.action_order.tolist()) != list(range(num_actions)):
        raise ValueError(f"the signature's action atoms do not name each of the "
                         f"{num_actions} actions once")
    return layout


def network_inputs(layout: FeatureLayout, features: Features
                   ) -> tuple[jax.Array, dict[str, jax.Array]]:
    """(float32[G] global inputs, entity domain -> float32[M_d, F_d]) of one context.

    Unbatched; vmap it over a leading axis of every feature array.
    """
    def column(name: str, scale: float) -> jax.Array:
        return jnp.asarray(features[name]).astype(jnp.float32) / scale

    glob = (jnp.stack([column(n, s) for n, s in layout.global_inputs])
            if layout.global_inputs else jnp.zeros((0,), jnp.float32))
    sizes = dict(layout.sizes)
    entities = {d: (jnp.stack([column(n, s) for n, s in cols], axis=-1) if cols
                    else jnp.zeros((sizes[d], 0), jnp.float32))
                for d, cols in layout.entity_inputs}
    return glob, entities
