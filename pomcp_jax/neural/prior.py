"""A trained policy network as the planner's tree prior.

Under the "puct" form the prior is the network's distribution itself: pi = softmax of the
logits over the node's legal actions. Under the pseudo-visit forms ("visits", "mean",
"unprune") the prior is a suggested set, as a rule mask is: the `top` legal actions by
probability, or, with a `threshold`, the legal actions whose probability is at least that
(possibly none: the node is then searched by plain UCB1).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from pomcp_jax import shipped
from pomcp_jax.domain import Features, Signature
from pomcp_jax.neural.layout import FeatureLayout, network_inputs
from pomcp_jax.neural.network import Params, logits


class PolicyPrior:
    """A policy network as a `features -> logits` prior that hashes by identity.

    Like `RulePrior`: the planner's config is a static jit argument, so it must be hashable,
    and a prior built `from_file` pickles as its recipe, so that worker processes load the
    file instead of receiving arrays.
    """

    def __init__(self, params: Params, layout: FeatureLayout, top: int = 1,
                 threshold: float | None = None, name: str = "policy",
                 recipe: tuple | None = None):
        if top < 1:
            raise ValueError(f"policy top must be >= 1, got {top}")
        if threshold is not None and not 0.0 < threshold <= 1.0:
            raise ValueError(f"policy threshold must be in (0, 1], got {threshold}")
        self.params = jax.tree_util.tree_map(jnp.asarray, params)
        self.layout = layout
        self.top = top
        self.threshold = threshold
        self.name = name
        self._recipe = recipe

    @classmethod
    def from_file(cls, path: str, domain: str, signature: Signature, num_actions: int,
                  top: int = 1, threshold: float | None = None) -> PolicyPrior:
        """The policy file at `path` for planning `domain` with `signature` (see
        `policy_file.load_policy` for what is refused). Memoized per process on the
        arguments and the file's (mtime, size), as `RulePrior.from_file`."""
        return cls._from_file(path, domain, signature, num_actions, top, threshold,
                              shipped.stamp(path))

    @classmethod
    @functools.lru_cache(maxsize=16)
    def _from_file(cls, path: str, domain: str, signature: Signature, num_actions: int,
                   top: int, threshold: float | None, stamp: tuple[int, int] | None
                   ) -> PolicyPrior:
        from pomcp_jax.neural.policy_file import load_policy

        params, layout, _ = load_policy(path, domain, signature, num_actions)
        rule = f"p >= {threshold:g}" if threshold is not None else f"top {top}"
        return cls(params, layout, top, threshold, name=f"{path} ({rule})",
                   recipe=(path, domain, signature, num_actions, top, threshold, stamp))

    def logits(self, features: Features) -> jax.Array:
        """float32[A] of one context (unbatched `Domain.features`)."""
        return logits(self.params, self.layout, *network_inputs(self.layout, features))

    def probabilities(self, features: Features, legal: jax.Array) -> jax.Array:
        """float32[A]: the softmax of the logits over the `legal` actions (bool[A]), 0 on
        the others."""
        return jax.nn.softmax(jnp.where(legal, self.logits(features), -jnp.inf))

    def suggested(self, probabilities: jax.Array, legal: jax.Array) -> jax.Array:
        """bool[A]: the suggested set of the module docstring, from `probabilities`."""
        if self.threshold is not None:
            return legal & (probabilities >= self.threshold)
        p, index = probabilities, jnp.arange(probabilities.shape[0])
        # b ranks above a: more probable, or as probable and first (ties broken by index)
        above = (p[None, :] > p[:, None]) | ((p[None, :] == p[:, None])
                                             & (index[None, :] < index[:, None]))
        rank = jnp.sum(above & legal[None, :], axis=1)
        return legal & (rank < self.top)

    def __reduce__(self):
        if self._recipe is None:
            raise TypeError(f"{self!r} was not built from a file and cannot be pickled")
        return (PolicyPrior._from_file, self._recipe)

    def __repr__(self) -> str:
        return f"PolicyPrior({self.name})"

