"""A policy network over the rules' features, trained with optax, as a tree prior.

`layout` maps a signature's features to network inputs, `network` is the MLP, `train` fits
it to the selected trace steps, `policy_file` stores it, and `prior.PolicyPrior` is what the
planner's config holds (`tree_knowledge="policy"`).
"""

from pomcp_jax.neural.layout import FeatureLayout, feature_layout
from pomcp_jax.neural.policy_file import load_policy, save_policy
from pomcp_jax.neural.prior import PolicyPrior
from pomcp_jax.neural.train import (
    TrainedPolicy,
    TrainOptions,
    fit,
    policy_meta,
    train_policy,
    train_policy_file,
)

__all__ = ["FeatureLayout", "PolicyPrior", "TrainOptions", "TrainedPolicy", "feature_layout",
           "fit", "load_policy", "policy_meta", "save_policy", "train_policy",
           "train_policy_file"]
