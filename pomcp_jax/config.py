"""The planner's static configuration, validated once before anything is traced."""

from __future__ import annotations

import dataclasses
from typing import Callable

import jax

from pomcp_jax.domain import Domain, Features

TREE_KNOWLEDGE = ("pure", "legal", "preferred", "rules")
ROLLOUT_KNOWLEDGE = ("pure", "legal", "preferred")

RuleFn = Callable[[Features], jax.Array]  # features -> bool[A]


class RulePrior:
    """Wraps a `features -> bool[A]` function so that it hashes by identity.

    The planner's config is a static jit argument, so it must be hashable; compiled rule
    objects need not be. Two distinct RulePriors never share a jit cache entry.
    """

    def __init__(self, fn: RuleFn, name: str = "rules"):
        self.fn = fn
        self.name = name

    def __call__(self, features: Features) -> jax.Array:
        return self.fn(features)

    def __repr__(self) -> str:
        return f"RulePrior({self.name})"


@dataclasses.dataclass(frozen=True)
class PlannerConfig:
    """How one POMCP search, and the particle belief around it, is run.

    Attributes:
      num_simulations: simulations per real step (the tree holds this + 1 nodes).
      num_particles: particles of the root belief; None means = num_simulations (the paper).
      tree_knowledge: "pure" (all actions), "legal" (illegal actions masked), "preferred"
        (legal + the domain's smart prior) or "rules" (legal + the rule prior).
      rollout_knowledge: "pure", "legal" or "preferred" (uniform over that set).
      exploration: the UCB constant c; None means the domain's reward range.
      prior_count: N(ha) given to each suggested action of a new node.
      prior_value: V(ha) given to it; None means c for rules (the paper) and 1 for preferred
        (Silver's code).
      rules: the rule prior (required for tree_knowledge="rules").
      max_depth: simulation horizon (tree + rollout steps); None means domain.max_steps.
      record_features: keep the root features of every real step in the episode record.
    """

    num_simulations: int = 4096
    num_particles: int | None = None
    tree_knowledge: str = "legal"
    rollout_knowledge: str = "legal"
    exploration: float | None = None
    prior_count: float = 10.0
    prior_value: float | None = None
    rules: RulePrior | None = None
    max_depth: int | None = None
    record_features: bool = False

    def validate(self, domain: Domain) -> "PlannerConfig":
        """Returns the config with defaults resolved for `domain`; raises ValueError."""
        if self.num_simulations < 1:
            raise ValueError(f"simulations must be >= 1, got {self.num_simulations}")
        if self.num_particles is not None and self.num_particles < 1:
            raise ValueError(f"particles must be >= 1, got {self.num_particles}")
        if self.tree_knowledge not in TREE_KNOWLEDGE:
            raise ValueError(f"unknown tree knowledge {self.tree_knowledge!r}; "
                             f"choose from {', '.join(TREE_KNOWLEDGE)}")
        if self.rollout_knowledge not in ROLLOUT_KNOWLEDGE:
            raise ValueError(f"unknown rollout knowledge {self.rollout_knowledge!r}; "
                             f"choose from {', '.join(ROLLOUT_KNOWLEDGE)}")
        if self.tree_knowledge == "rules" and self.rules is None:
            raise ValueError("tree knowledge 'rules' needs a rules function (--rules FILE)")
        if self.tree_knowledge == "rules" and domain.signature is None:
            raise ValueError(f"domain {domain.name!r} has no feature map, so no rules")
        if self.prior_count < 0:
            raise ValueError(f"prior count must be >= 0, got {self.prior_count}")
        if self.max_depth is not None and self.max_depth < 1:
            raise ValueError(f"max depth must be >= 1, got {self.max_depth}")
        if self.exploration is not None and self.exploration < 0:
            raise ValueError(f"exploration constant must be >= 0, got {self.exploration}")
        c = domain.reward_range if self.exploration is None else self.exploration
        prior_value = self.prior_value
        if prior_value is None:
            prior_value = 1.0 if self.tree_knowledge == "preferred" else c
        return dataclasses.replace(
            self,
            num_particles=self.num_particles or self.num_simulations,
            exploration=float(c),
            prior_value=float(prior_value),
            max_depth=self.max_depth or domain.max_steps,
        )

    @property
    def needs_summary_in_tree(self) -> bool:
        return self.tree_knowledge in ("preferred", "rules")

    def describe(self) -> dict:
        """A JSON-ready view (the rules function by name)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["rules"] = None if self.rules is None else self.rules.name
        return out
