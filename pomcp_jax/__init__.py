"""pomcp-jax: batch POMCP in JAX, guided by ASP rules learned from its own executions.

The public API, for scripts and notebooks:

    import domains
    from pomcp_jax import PlannerConfig, RulePrior, evaluate
    rocks = domains.make("rocksample", layout="paper-12x4")
    rules = RulePrior.from_file("rules/rocksample_paper.lp", rocks.signature,
                                rocks.num_actions)
    run = evaluate(rocks, PlannerConfig(num_simulations=1024, tree_knowledge="rules",
                                        rules=rules), seed=0, episodes=10)
    run.summary()["discounted_return_mean"]

A loop of the user's own plans one step at a time (`pomcp_jax.planner`):
`initial_belief`, then per real step `plan` -> act -> `update_belief`
(examples/step_by_step.py).
"""

__version__ = "0.1.0"

from pomcp_jax.xla_flags import set_options

set_options()  # before anything starts JAX's backend (see pomcp_jax/xla_flags.py)

from pomcp_jax.asp import compile_rules, verify_rules
from pomcp_jax.config import PlannerConfig, RulePrior
from pomcp_jax.episode import EpisodeResult, run_episode, run_episodes, sample_instances
from pomcp_jax.evaluate import Evaluation, evaluate
from pomcp_jax.inspect_tree import step_tree, tree_dict, tree_dot
from pomcp_jax.learn import learn_rules
from pomcp_jax.planner import Belief, Decision, initial_belief, plan, update_belief
from pomcp_jax.search import search
from pomcp_jax.tree import Tree

__all__ = [
    "Belief", "Decision", "EpisodeResult", "Evaluation", "PlannerConfig", "RulePrior", "Tree",
    "compile_rules", "evaluate", "initial_belief", "learn_rules", "plan", "run_episode",
    "run_episodes", "sample_instances", "search", "step_tree", "tree_dict", "tree_dot",
    "update_belief", "verify_rules",
]
