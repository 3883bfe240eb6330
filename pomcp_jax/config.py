"""The planner's static configuration, validated once before anything is traced."""

from __future__ import annotations

import dataclasses
import functools
import math
import multiprocessing
from collections.abc import Callable

import jax

from pomcp_jax import shipped
from pomcp_jax.action_selection import PRIOR_FORMS
from pomcp_jax.domain import Domain, Features
from pomcp_jax.neural.prior import PolicyPrior

TREE_KNOWLEDGE = ("pure", "legal", "preferred", "rules", "policy")
ROLLOUT_KNOWLEDGE = ("pure", "legal", "preferred")

# The tree prior's form when none is given, per tree knowledge: for rules the one chosen by
# measurement (docs/results.md, "Soft guidance": the paper's pseudo-visits loop on Battery
# and repeat checks on RockSample, PUCT never fell below legal knowledge); for preferred
# knowledge the classic code's pseudo-visits, whose published figures it reproduces; for a
# policy network PUCT, the form that reads its probabilities rather than a set.
PRIOR_FORM_DEFAULTS = {"rules": "puct", "preferred": "visits", "policy": "puct"}
# Simulations per real step unless told otherwise: the planner's, the CLI's and a sweep's.
DEFAULT_SIMS = 4096

RuleFn = Callable[[Features], jax.Array]  # features -> bool[A]


class RulePrior:
    """A `features -> bool[A]` rule mask that hashes by identity.

    The planner's config is a static jit argument, so it must be hashable; compiled rule
    objects need not be. Two distinct RulePriors never share a jit cache entry. A prior
    built `from_file` pickles as its recipe (file, signature, engine), so that worker
    processes rebuild it instead of shipping compiled objects or clingo handles.
    """

    def __init__(self, fn: RuleFn, name: str = "rules", recipe: tuple | None = None):
        self.fn = fn
        self.name = name
        self._recipe = recipe

    @classmethod
    def from_file(cls, path: str, signature, num_actions: int, engine: str = "compiled",
                  consts: dict[str, int] | None = None, verify: bool = True) -> RulePrior:
        """The rules of `path`, compiled to arrays or (engine="clingo") solved by clingo.

        `consts` are clingo's `-c NAME=VALUE`. With `verify` (the default) the compiled mask
        is first checked against clingo on a few hundred random contexts and any
        disagreement is a ValueError naming the context: no file plans with a mask clingo
        disagrees with. A file that suggests no action is a ValueError too. Memoized per
        process, so that configs unpickled in a worker compare equal (and hit the same jit
        cache entry) as long as they name the same file.
        """
        return cls._from_file(path, signature, num_actions, engine,
                              tuple(sorted((consts or {}).items())), verify,
                              shipped.stamp(path))

    @classmethod
    @functools.lru_cache(maxsize=64)
    def _from_file(cls, path: str, signature, num_actions: int, engine: str,
                   consts: tuple[tuple[str, int], ...], verify: bool,
                   stamp: tuple[int, int] | None = None) -> RulePrior:
        """`from_file`, memoized on its arguments and the file's `shipped.stamp`."""
        from pomcp_jax.asp import check_before_planning, clingo_mask_fn, compile_rules
        from pomcp_jax.asp.verify import SUGGESTS_NOTHING

        if engine not in ("compiled", "clingo"):
            raise ValueError(f"unknown rules engine {engine!r}; choose compiled or clingo")
        if engine == "clingo":  # clingo is the reference: nothing to check it against
            fn = clingo_mask_fn(path, signature, num_actions, consts=dict(consts))
            if not fn.engine.actions:
                raise ValueError(f"{path}: {SUGGESTS_NOTHING}")
        else:
            compiled = compile_rules(path, signature, num_actions, consts=dict(consts))
            if verify:
                check_before_planning(compiled)
            elif compiled.suggests_nothing:
                raise ValueError(f"{path}: {SUGGESTS_NOTHING}")
            fn = compiled.mask
        name = (path if engine == "compiled" else f"clingo:{path}") + "".join(
            f" -c {k}={v}" for k, v in consts)
        # the workers rebuild it from the recipe; this process has verified it already
        return cls(fn, name=name,
                   recipe=(path, signature, num_actions, engine, consts, False, stamp))

    def __call__(self, features: Features) -> jax.Array:
        return self.fn(features)

    def __reduce__(self):
        if self._recipe is None:
            raise TypeError(f"{self!r} was not built from a file and cannot be pickled")
        return (RulePrior._from_file, self._recipe)

    def __repr__(self) -> str:
        return f"RulePrior({self.name})"


def _refuse_in_worker_bootstrap() -> None:
    """A planner started while a spawned worker imports the user's script: the script runs
    its planning at import time (no `__main__` guard), and every worker would plan again.
    Python's own error names neither this library nor the fix; this one does."""
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise RuntimeError(
            "pomcp-jax: a worker process is importing your script and the script plans at "
            "import time; with workers > 1 put the planning code under `if __name__ == "
            "\"__main__\":` (worker processes are spawned and re-import the main script), "
            "or pass workers=1")


@dataclasses.dataclass(frozen=True)
class PlannerConfig:
    """How one POMCP search, and the particle belief around it, is run.

    Attributes:
      num_simulations: simulations per real step (the tree holds this + 1 nodes).
      num_particles: particles of the root belief; None means = num_simulations (the paper).
      tree_knowledge: "pure" (all actions), "legal" (illegal actions masked), "preferred"
        (legal + the domain's smart prior), "rules" (legal + the rule prior) or "policy"
        (legal + a policy network's prior).
      rollout_knowledge: "pure", "legal" or "preferred" (uniform over that set).
      exploration: the UCB constant c; None means the domain's reward range.
      prior_form: how the tree prior acts (see `pomcp_jax.action_selection`): "visits"
        (the paper's pseudo-visits), "mean" (pseudo-visits at the node's mean return, in
        the descent only), "puct" (an exploration bonus) or "unprune" (progressive
        unpruning); None means PRIOR_FORM_DEFAULTS (puct for rules and policy, visits for
        preferred).
      prior_count: "visits", "mean": the pseudo-visits of each suggested action; "puct":
        the extra weight of a suggested action in pi (unused for a policy, whose pi is its
        softmax); "unprune": the visits of a node
        before its unsuggested actions join.
      prior_value: "visits": V(ha) given to a suggested action; None means c (the paper's
        choice for rules). Unused by the other forms.
      prior_depth: the deepest nodes that get the prior: 0 the root only (the authors'
        code), d nodes up to d edges below the root, None every node.
      rules: the rule prior (required for tree_knowledge="rules").
      policy: the policy network prior (required for tree_knowledge="policy").
      max_depth: simulation horizon (tree + rollout steps); None means domain.max_steps.
      record_features: keep the root features of every real step in the episode record.
      sim_batch: simulations run together within one tree (`pomcp_jax.search`): K descents
        under a virtual loss, then their K rollouts vmapped; 1 is sequential POMCP. Must
        divide num_simulations.
    """

    num_simulations: int = DEFAULT_SIMS
    num_particles: int | None = None
    tree_knowledge: str = "legal"
    rollout_knowledge: str = "legal"
    exploration: float | None = None
    prior_form: str | None = None
    prior_count: float = 10.0
    prior_value: float | None = None
    prior_depth: int | None = None
    rules: RulePrior | None = None
    policy: PolicyPrior | None = None
    max_depth: int | None = None
    record_features: bool = False
    sim_batch: int = 1

    def validate(self, domain: Domain) -> PlannerConfig:
        """Returns the config with defaults resolved for `domain`; raises ValueError."""
        _refuse_in_worker_bootstrap()
        if self.num_simulations < 1:
            raise ValueError(f"simulations must be >= 1, got {self.num_simulations}")
        if self.sim_batch < 1:
            raise ValueError(f"sim batch must be >= 1, got {self.sim_batch}")
        if self.num_simulations % self.sim_batch:
            raise ValueError(f"sim batch {self.sim_batch} must divide the simulations "
                             f"({self.num_simulations})")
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
        if self.tree_knowledge == "policy" and self.policy is None:
            raise ValueError("tree knowledge 'policy' needs a policy network (--policy FILE)")
        if self.tree_knowledge == "policy" and domain.signature is None:
            raise ValueError(f"domain {domain.name!r} has no feature map, so no policy")
        prior_form = self.prior_form or PRIOR_FORM_DEFAULTS.get(self.tree_knowledge, "visits")
        if prior_form not in PRIOR_FORMS:
            raise ValueError(f"unknown prior form {prior_form!r}; "
                             f"choose from {', '.join(PRIOR_FORMS)}")
        if self.prior_count < 0:
            raise ValueError(f"prior count must be >= 0, got {self.prior_count}")
        if self.prior_depth is not None and self.prior_depth < 0:
            raise ValueError(f"prior depth must be >= 0 (0 = the root only), "
                             f"got {self.prior_depth}")
        if self.max_depth is not None and self.max_depth < 1:
            raise ValueError(f"max depth must be >= 1, got {self.max_depth}")
        if self.exploration is not None and not 0 <= self.exploration < math.inf:
            raise ValueError(f"exploration constant must be finite and >= 0, got "
                             f"{self.exploration}")
        for name in ("prior_count", "prior_value"):
            if getattr(self, name) is not None and not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name.replace('_', ' ')} must be finite, got "
                                 f"{getattr(self, name)}")
        c = domain.reward_range if self.exploration is None else self.exploration
        # Default V(ha) = c for every prior: optimistic, as the paper sets it for rules. The
        # classic code's V = 1 for preferred actions sits far below RockSample's returns
        # (~10-20) and makes the preferred tree prior worse than none: classic-7x8 at 2^10,
        # 16 paired episodes: V = 1 3.75 vs V = c 15.51 (legal 10.91).
        prior_value = c if self.prior_value is None else self.prior_value
        return dataclasses.replace(
            self,
            num_particles=self.num_particles or self.num_simulations,
            exploration=float(c),
            prior_form=prior_form,
            prior_value=float(prior_value),
            max_depth=self.max_depth or domain.max_steps,
        )

    @property
    def has_tree_prior(self) -> bool:
        return self.tree_knowledge in ("preferred", "rules", "policy")

    @property
    def prior_probabilities(self) -> bool:
        """Whether the tree keeps a prior distribution per node (`Tree.prior_probs`): a
        policy network under the puct form."""
        return self.tree_knowledge == "policy" and self.prior_form == "puct"

    @property
    def prior_below_root(self) -> bool:
        """Whether nodes other than the root get the tree prior."""
        return self.has_tree_prior and self.prior_depth != 0

    @property
    def pseudo_visits(self) -> tuple[float, float]:
        """(N, V) the statistics of a suggested action start from: the prior's under the
        "visits" form, (0, 0) under the forms that keep the statistics real."""
        if self.prior_form == "visits":
            return self.prior_count, self.prior_value
        return 0.0, 0.0

    @property
    def needs_node_summaries(self) -> bool:
        """Whether a search keeps a belief summary per node (for priors or rollouts)."""
        return self.prior_below_root or self.rollout_knowledge == "preferred"

    def describe(self) -> dict:
        """A JSON-ready view (the rules function by name)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["rules"] = None if self.rules is None else self.rules.name
        out["policy"] = None if self.policy is None else self.policy.name
        return out
