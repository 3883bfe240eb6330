"""Plan, act and update the belief in a loop of your own (pomcp_jax.planner).

RockSample paper-12x4 with the paper's rules as the tree prior. The "world" here is the
domain's own `step` on a hidden true state, standing in for whatever the agent acts in; the
planner sees only the actions, the observations and the observable part of the state.

    python examples/step_by_step.py --sims 1024 --steps 20
"""

from __future__ import annotations

import argparse

import numpy as np

import domains
from pomcp_jax import PlannerConfig, RulePrior, planner, rng


def main(argv: list[str] | None = None) -> float:
    """Plays one episode and prints every step; returns the discounted return."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sims", type=int, default=1024, help="simulations per step")
    parser.add_argument("--steps", type=int, help="real steps at most (default: the domain's)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    domain = domains.make("rocksample", layout="paper-12x4")
    rules = RulePrior.from_file("rules/rocksample_paper.lp", domain.signature,
                                domain.num_actions)
    config = PlannerConfig(num_simulations=args.sims, tree_knowledge="rules", rules=rules)
    key = rng.key(args.seed)
    k_instance, k_world, k_belief, k_run = rng.split(key, 4)

    instance = domain.sample_instance(k_instance)
    state = domain.sample_state(k_world, instance)  # the world's hidden truth
    belief = planner.initial_belief(k_belief, domain, config, instance)
    total, weight = 0.0, 1.0
    for t in range(args.steps or domain.max_steps):
        k_plan, k_step, k_update = rng.split(rng.fold_in(k_run, t), 3)
        decision = planner.plan(k_plan, domain, config, instance, belief, state)
        action = int(decision.action)

        # Acting in the world: replace these two lines with your own environment.
        next_state, obs, reward, done = domain.step(k_step, state, action, instance)
        obs, reward, done = int(obs), float(reward), bool(done)

        belief, depleted = planner.update_belief(k_update, domain, instance, belief, state,
                                                 action, obs, next_state)
        total += weight * reward
        weight *= domain.discount
        guess = np.asarray(belief.summary.p_valuable).round(2)
        print(f"step {t:2d}: {domain.action_names[action]:<7} obs {obs} reward {reward:+6.1f}"
              f"  Q {float(decision.q_values[action]):6.2f}  P(valuable) {guess}"
              + ("  (belief redrawn)" if bool(depleted) else ""))
        state = next_state
        if done:
            break
    print(f"discounted return {total:.3f}")
    return total


if __name__ == "__main__":
    main()
