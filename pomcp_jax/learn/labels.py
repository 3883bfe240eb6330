"""Domain labellers: which grounding of each action atom a trace step executed, and the
derived labels (RockSample's `target(R)`) that the features alone do not say.

A labeller maps `Traces` to `Labels`. The generic one serves domains whose action atoms are
0-ary or offset by their argument (Battery, `check(R)`); RockSample needs its own because
`east` and `exit` share action 1 and `sample(R)` names the rock under the agent.

RockSample decisions (documented here because the learner's examples depend on them):
* `exit` is executed when action east is taken after the episode's last sample (no rock is
  a target: the agent is on its way out, and the step at x = N-1 leaves the grid); then
  `east` counts as *not* taken, so `east` rules describe moves towards a rock and `exit`
  rules leaving. The paper maps `exit` to east and reads its rule as the decision to leave
  ("the agent decides to exit the grid when at least 25 % of rocks have been sampled
  and ..."). Counting only the last step as `exit` would make the walk to the exit `east`
  steps: `east` rules then learn that walk and no move towards a target pays for itself
  (docs/results.md section 4, the head ablation).
* The executed grounding of `sample` is the unsampled rock at the agent's cell (dist = 0);
  a sample on an empty cell has no grounding and gives no `sample` example at that step.
* `target(R)` holds at step t for the rock sampled at the first step t' >= t of the episode
  that samples a rock; after the episode's last sample no rock is a target.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pomcp_jax.traces import Traces, episode_steps

NOT_TAKEN = -1  # the atom's action was not taken at this step
NO_GROUNDING = -2  # taken, but no grounding applies (no example at this step)


@dataclasses.dataclass(frozen=True)
class Labels:
    """Per trace step (leading axis S).

    Attributes:
      executed: action atom name -> int32[S]: the executed grounding index (0 for a 0-ary
        atom), NOT_TAKEN or NO_GROUNDING.
      derived: derived predicate name -> bool[S, n] labels (e.g. target: bool[S, M]).
    """

    executed: dict[str, np.ndarray]
    derived: dict[str, np.ndarray]


def generic_labels(traces: Traces, signature) -> Labels:
    """0-ary atoms are executed when their action is; offset atoms at action + argument."""
    action = traces.steps["action"]
    sizes = dict(signature.entities)
    executed = {}
    for atom in signature.actions:
        if atom.offset_arg:
            n = sizes[atom.args[0]]
            g = action - atom.action
            executed[atom.name] = np.where((g >= 0) & (g < n), g, NOT_TAKEN).astype(np.int32)
        elif not atom.args:
            executed[atom.name] = np.where(action == atom.action, 0, NOT_TAKEN).astype(np.int32)
        else:
            raise ValueError(f"action atom {atom.name}/{len(atom.args)} needs a domain "
                             "labeller to say which grounding a step executed")
    if signature.derived:
        names = ", ".join(p.name for p in signature.derived)
        raise ValueError(f"derived predicates {names} need a domain labeller")
    return Labels(executed, {})


def rocksample_labels(traces: Traces, signature) -> Labels:
    """The RockSample labeller (see the module docstring for its decisions)."""
    from domains.rocksample import CHECK, EAST, NORTH, SAMPLE, SOUTH, WEST

    m = dict(signature.entities)["rock"]
    action = traces.steps["action"]
    here = (traces.features["dist"] == 0) & ~traces.features["sampled"].astype(bool)  # [S, M]
    rock_here = np.where(here.any(1), here.argmax(1), NO_GROUNDING)
    taken = lambda a: np.where(action == a, 0, NOT_TAKEN).astype(np.int32)
    sampled_rock = np.where(action == SAMPLE, rock_here, NOT_TAKEN).astype(np.int32)
    target = np.zeros((traces.num_steps, m), bool)
    for steps in episode_steps(traces):
        nxt = NO_GROUNDING
        for s in steps[::-1]:
            if sampled_rock[s] >= 0:
                nxt = sampled_rock[s]
            if nxt >= 0:
                target[s, nxt] = True
    leaving = (action == EAST) & ~target.any(1)
    check = action - CHECK
    executed = {
        "north": taken(NORTH), "south": taken(SOUTH), "west": taken(WEST),
        "east": np.where((action == EAST) & ~leaving, 0, NOT_TAKEN).astype(np.int32),
        "exit": np.where(leaving, 0, NOT_TAKEN).astype(np.int32),
        "sample": sampled_rock,
        "check": np.where((check >= 0) & (check < m), check, NOT_TAKEN).astype(np.int32),
    }
    return Labels(executed, {"target": target})


LABELLERS = {"rocksample": rocksample_labels}


def label(traces: Traces, signature) -> Labels:
    """The labels of `traces` by its domain's labeller (the generic one by default)."""
    return LABELLERS.get(traces.domain, generic_labels)(traces, signature)
