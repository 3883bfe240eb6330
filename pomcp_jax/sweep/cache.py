"""A sweep's traces and learned rules, each made once and reused.

Files are named by the hash of their recipe and written atomically (a temporary file moved
into place), so a killed sweep leaves no half-written file that a rerun would trust, and a
file made by one sweep serves every other sweep beside it with the same recipe.
"""

from __future__ import annotations

import glob
import os

import domains
from pomcp_jax import distributed
from pomcp_jax.learn import version
from pomcp_jax.sweep.identity import digest
from pomcp_jax.sweep.schema import RuleSet, Sweep, find_file, learn_options, trace_recipe


def made(workdir: str, kind: str, name: str) -> str | None:
    """An existing `kind/name` file of this sweep's workdir or of another sweep's beside it.

    Files are named by the hash of their recipe, so another sweep's is the same file: the
    RockSample study's two sweeps train on the same traces, an hour of simulation. In a
    multi-process run the answer, and the file, are process 0's on every process.
    """
    found = _made_here(workdir, kind, name) if distributed.is_leader() else None
    return distributed.share_file(found, os.path.join(workdir, kind, name))


def _made_here(workdir: str, kind: str, name: str) -> str | None:
    own = os.path.join(workdir, kind, name)
    if os.path.exists(own):
        return own
    others = glob.glob(os.path.join(glob.escape(os.path.dirname(workdir) or "."), "*.work",
                                    kind, glob.escape(name)))
    return min(others, default=None)


def _temporary(path: str) -> str:
    """A name beside `path`, with its extension, that no other process writes."""
    stem, ext = os.path.splitext(path)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    return f"{stem}.tmp{os.getpid()}{ext}"


def _domain(name: str, options: dict):
    """The domain of a recipe, its options of the types the domain declares (a TOML 5
    for a float option is 5.0, as on the command line; a plugin's are taken as given)."""
    spec = domains.spec(name).options
    return domains.make(name, **{k: v if spec[k].type is None else spec[k].type(v)
                                 for k, v in options.items() if v is not None})


def trace_file(recipe: dict, workdir: str, workers: int, progress: bool = False) -> str:
    """The trace file of `recipe` (`trace_recipe`), recorded once and reused."""
    from pomcp_jax.config import PlannerConfig
    from pomcp_jax.traces import load_traces, record, save_traces

    name = digest(recipe)[:16] + ".npz"
    path = os.path.join(workdir, "traces", name)
    if (distributed.is_leader() and not _made_here(workdir, "traces", name)
            and (longer := _longer_recording(recipe, workdir))):
        save_traces(load_traces(longer).first_episodes(recipe["episodes"]), path)
    if found := made(workdir, "traces", name):
        return found
    tmp = _temporary(path)
    domain = _domain(recipe["domain"], recipe["options"])
    config = PlannerConfig(num_simulations=recipe["sims"], tree_knowledge=recipe["knowledge"],
                           rollout_knowledge=getattr(domain, "rollout_knowledge", "legal"))
    record(domain, config, tmp, seed=recipe["seed"], episodes=recipe["episodes"],
           workers=workers, progress=progress)
    os.replace(tmp, path)
    return distributed.share_file(path, path)


def _longer_recording(recipe: dict, workdir: str) -> str | None:
    """A trace file of this sweep's or another's beside it that recorded `recipe` for more
    episodes: its first episodes are this recipe's (`Traces.first_episodes`), so the
    10..300-episode training sets of a data-efficiency study come out of the 1000-episode
    one instead of being played again."""
    from pomcp_jax.traces import recorded_episodes

    for path in sorted(glob.glob(os.path.join(glob.escape(os.path.dirname(workdir) or "."),
                                              "*.work", "traces", "*.npz"))):
        n = recorded_episodes(path)
        if (n is not None and n > recipe["episodes"]
                and os.path.basename(path) == digest({**recipe, "episodes": n})[:16] + ".npz"):
            return path
    return None


def learned_rules(recipe: dict, domain: str, options: dict, workdir: str, workers: int,
                  what: str = "rules") -> str:
    """The rule file (what="rules") or the policy network file (what="policy") learned by
    `recipe` ({traces, learn}) from the same traces and examples, made once and reused (per
    learner version: a file of an older learner is not)."""
    from pomcp_jax.learn.rule_file import learn_rule_file

    traces_recipe = trace_recipe(domain, options, recipe["traces"])
    options = traces_recipe["options"]  # the training domain
    key = {"domain": domain, "options": options, **recipe, "learner": version.LEARNER_VERSION}
    folder, suffix = ("rules", ".lp") if what == "rules" else ("policies", ".npz")
    if what == "policy":  # a network also depends on how it is trained
        from pomcp_jax.neural.train import default_options

        key["train"] = default_options()
    name = digest(key)[:16] + suffix
    if found := made(workdir, folder, name):
        return found
    path = os.path.join(workdir, folder, name)
    traces = trace_file(traces_recipe, workdir, workers)
    if distributed.is_leader():  # the others get its file: a clock-limited learner may differ
        tmp = _temporary(path)
        if what == "rules":
            learn_rule_file(traces, tmp, learn_options(recipe["learn"]), domain_name=domain)
        else:
            from pomcp_jax.neural import train_policy_file

            learn = learn_options(recipe["learn"])
            train_policy_file(traces, tmp, learn.select, learn.quantile, learn.fraction,
                              learn.seed, domain_name=domain)
        os.replace(tmp, path)
    return distributed.share_file(path, path)


def rules_path(ruleset: RuleSet, sweep: Sweep, workdir: str, workers: int,
               what: str = "rules") -> str:
    """The file of a rule set, or (what="policy") of the policy network trained on a learned
    one's examples; a learned one is made on first use (training domain = the sweep's fixed
    domain options, overridden by the recipe's traces.domain)."""
    if ruleset.path:
        return find_file(ruleset.path, sweep.source)
    options = {k: sweep.fixed.get(k) for k in domains.option_names(sweep.domain)}
    options = {k: v for k, v in options.items() if v is not None}
    return learned_rules(ruleset.recipe, sweep.domain, options, workdir, workers, what)
