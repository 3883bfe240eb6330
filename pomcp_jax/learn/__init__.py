"""The rule learner: traces -> examples (paper 5.2) -> search space -> coverage -> clingo
selection -> a rule file. `learn_rules` is the one-call entry point; the stages are public
for tests, the benchmark and the robustness study."""

from pomcp_jax.learn.distance import distance
from pomcp_jax.learn.examples import ExampleSet, build_examples, to_ilasp
from pomcp_jax.learn.learner import HeadResult, LearnResult, learn, learn_head, learn_rules
from pomcp_jax.learn.space import Bias, build_space, load_bias, parse_bias
from pomcp_jax.learn.version import LEARNER_VERSION

__all__ = [
    "LEARNER_VERSION", "Bias", "ExampleSet", "HeadResult", "LearnResult", "build_examples",
    "build_space", "distance", "learn", "learn_head", "learn_rules", "load_bias", "parse_bias",
    "to_ilasp",
]
