"""Step-by-step planning for a loop the user owns: plan, act in the world, update the belief.

`run_episodes` plays whole episodes inside one jitted function, against the domain's own
`step`. A program that acts in a world of its own (a robot, a game, another simulator) calls
these instead, once per real step:

    belief = planner.initial_belief(key, domain, config, instance)
    decision = planner.plan(key_plan, domain, config, instance, belief, state)
    ...  # act with decision.action in the world, receive the observation
    belief, depleted = planner.update_belief(key_update, domain, instance, belief, state,
                                             decision.action, obs, next_state)

They are the steps `episode.run_episode` takes (search from the particles, the greedy root
action, the exact summary update, the particle filter), jitted one by one. `state` arguments
need only their observable part to be real (e.g. RockSample's agent cell and sampled rocks):
legal actions, features and reinvigorated particles read nothing else. examples/
step_by_step.py is a runnable loop.
"""

from __future__ import annotations

import functools

import chex
import jax

from pomcp_jax import belief as particle_filter
from pomcp_jax import prior, rng
from pomcp_jax.action_selection import best_action
from pomcp_jax.config import PlannerConfig
from pomcp_jax.domain import Domain, Instance, State, Summary
from pomcp_jax.search import search
from pomcp_jax.tree import Tree, q_values


@chex.dataclass(frozen=True)
class Belief:
    """The agent's belief. P = `config.num_particles`.

    Attributes:
      particles: a State with leading axis P (the particle filter's belief).
      summary: the exact belief summary of the real history (reinvigorates the particles
        after a depletion; the search's root summary is estimated from the particles).
    """

    particles: State
    summary: Summary


@chex.dataclass(frozen=True)
class Decision:
    """One search's outcome. A = `domain.num_actions`, N = simulations + 1.

    Attributes:
      action: int32[] the root's greedy action among the allowed ones.
      q_values: float32[A] V(ha) at the root (0 for unvisited actions).
      visits: float32[A] N(ha) at the root (prior pseudo-visits included).
      tree: the search tree (capacity N, root at node 0).
    """

    action: jax.Array
    q_values: jax.Array
    visits: jax.Array
    tree: Tree


@functools.partial(jax.jit, static_argnames=("domain", "config"))
def initial_belief(key: rng.Key, domain: Domain, config: PlannerConfig, instance: Instance
                   ) -> Belief:
    """The belief before any action: `config.num_particles` particles from the domain's
    initial belief and its exact initial summary. Unbatched; `key` is uint32[2]."""
    config = config.validate(domain)
    return Belief(particles=domain.initial_belief(key, instance, config.num_particles),
                  summary=domain.initial_summary(instance))


@functools.partial(jax.jit, static_argnames=("domain", "config"))
def plan(key: rng.Key, domain: Domain, config: PlannerConfig, instance: Instance,
         belief: Belief, state: State) -> Decision:
    """One POMCP search from `belief` and the action to take.

    Args:
      key: uint32[2].
      domain, config: static (hashable); `config` is validated for `domain` here.
      instance: the scenario (unbatched).
      belief: the current belief.
      state: a state whose observable part is the real one now.

    Returns:
      The Decision; the action is `best_action` over the actions the tree knowledge allows.
    """
    config = config.validate(domain)
    k_search, k_act = rng.split(key)
    root_summary = domain.summary_from_particles(belief.particles, belief.summary, instance)
    tree = search(k_search, domain, config, instance, belief.particles, state, root_summary)
    allowed = prior.allowed_actions(domain, config.tree_knowledge, state, instance)
    return Decision(action=best_action(k_act, tree, allowed), q_values=q_values(tree, 0),
                    visits=tree.visits[0], tree=tree)


@functools.partial(jax.jit, static_argnames=("domain",))
def update_belief(key: rng.Key, domain: Domain, instance: Instance, belief: Belief,
                  state: State, action: jax.Array, obs: jax.Array, next_state: State
                  ) -> tuple[Belief, jax.Array]:
    """The belief after the real `action` (int32[]) and observation `obs` (int32[]).

    `state` is the state before the action and `next_state` the state after it; only their
    observable parts are read. Call it while the episode goes on (the step did not end it):
    particles whose step would have ended it are dropped. Returns (the new belief,
    depleted: bool[], True when no particle explained `obs` and the particles were redrawn
    from the exact summary).
    """
    summary = domain.update_summary(belief.summary, state, action, obs, instance)
    particles, depleted = particle_filter.update(key, domain, instance, belief.particles,
                                                 action, obs, summary, next_state)
    return Belief(particles=particles, summary=summary), depleted
