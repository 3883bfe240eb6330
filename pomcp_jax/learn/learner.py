"""The learning pipeline: examples -> space -> coverage -> exact selection -> a rule file.

One task per head predicate (the paper's independence assumption: each action's rules are
learned apart), run in `workers` threads. Every candidate of the mode bias takes part:
`exact.prepare` reduces each head's problem exactly (candidates that cannot pay for their
length, identical coverage, the bound rule, dominance) and `exact.search` proves the optimum
over the whole space, or reports the best hypothesis found with a proven lower bound (its
gap) when the time limit stops it. Limits: `time_limit` per head (wall clock), `budget` for
all heads, or `conflicts` (clingo's conflicts per pool: load-independent).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import threading
import time

import numpy as np

from pomcp_jax.learn import coverage as C
from pomcp_jax.learn import exact as X
from pomcp_jax.learn import reduce as R
from pomcp_jax.learn import select as S
from pomcp_jax.learn import version
from pomcp_jax.learn.examples import ExampleSet
from pomcp_jax.learn.space import Bias, build_space, conditions_text, space_size

# wall seconds per head (cut_lp and its mip, where they ran, are part of search)
STAGES = ("space", "coverage", "reduction", "search", "cut_lp", "mip", "weak")


@dataclasses.dataclass(frozen=True)
class LearnedRule:
    text: str
    covers: int  # weight of examples it derives correctly and does not violate
    violates: int  # weight of examples it derives an excluded atom of


@dataclasses.dataclass(frozen=True)
class HeadResult:
    """One head's learning task. Weights are merged-example weights (= raw examples).

    uncovered/total: example weight not covered / all; space: |S_M|; distinct: candidates
    with distinct coverage that can pay for their length; sizes: candidates left after each exact
    reduction (`exact.Proof.sizes`); cost: the objective of the rules (penalty * uncovered +
    length); bound: a proven lower bound on the optimum over the whole space; optimal:
    bound == cost (proven); proof: how (`exact.Proof.proof`); pool: candidates clingo (or
    the MIP) was given last; seconds: wall (and *_cpu process CPU) seconds per stage.
    """

    head: str
    rules: tuple[LearnedRule, ...]
    uncovered: int
    total: int
    positives_uncovered: int
    counterexamples_uncovered: int
    space: int
    distinct: int
    sizes: dict
    cost: int
    bound: int
    optimal: bool
    proof: str | None
    pool: int
    seconds: dict
    weak: tuple = ()
    weak_respected: int = 0
    weak_total: int = 0

    @property
    def gap(self) -> int:
        return self.cost - self.bound


def lexicographic_penalty(length: np.ndarray, positives: int) -> int:
    """A penalty P that makes ILASP's sum lexicographic (coverage first, then length): in a
    lexicographically optimal H every rule covers some positive example no other rule does
    (else dropping it keeps the coverage and shortens H), so len(H) < P = 1 + max len *
    (number of positive examples) and one uncovered unit outweighs any length."""
    return 1 + int(length.max(initial=1)) * max(int(positives), 1)


@dataclasses.dataclass(frozen=True)
class HeadTask:
    """One head after coverage and the exact reductions (`exact.prepare`), ready to search."""

    head: str
    with_var: bool
    space: object
    distinct: int
    prep: X.Prepared
    seconds: dict


def prepare_head(examples: ExampleSet, bias: Bias, signature, head: str, with_var: bool,
                 penalty: int | None = 1) -> HeadTask:
    """The space, its coverage and the exact reductions of one head."""
    task = examples.tasks[head]
    n = dict(signature.entities)[bias.entity] if bias.entity else 1
    t0, c0 = time.perf_counter(), time.process_time()
    space = build_space(bias, head, with_var)
    t1, c1 = time.perf_counter(), time.process_time()
    cov = C.coverage(space, task, examples, n)
    t2, c2 = time.perf_counter(), time.process_time()
    positive = task.inc >= 0
    p_eff = penalty if penalty is not None else lexicographic_penalty(space.length,
                                                                      positive.sum())
    prep = X.prepare(R.problem(cov.pos, cov.bad, positive, task.weight, space.length, p_eff))
    t3, c3 = time.perf_counter(), time.process_time()
    # *_cpu: process CPU seconds (all threads: per stage only with workers=1)
    seconds = {"space": t1 - t0, "coverage": t2 - t1, "reduction": t3 - t2,
               "space_cpu": c1 - c0, "coverage_cpu": c2 - c1, "reduction_cpu": c3 - c2}
    return HeadTask(head, with_var, space, prep.sizes["distinct"], prep, seconds)


def finish_head(examples: ExampleSet, bias: Bias, signature, job: HeadTask,
                time_limit: float = 10.0, strategy: str = "usc",
                conflicts: int | None = None, prove: str = "bounds") -> HeadResult:
    """The search of a prepared head (`exact.search`; with prove="lp" then the cut LP), its
    rules and coverage."""
    head, with_var, space = job.head, job.with_var, job.space
    n = dict(signature.entities)[bias.entity] if bias.entity else 1
    t0, c0 = time.perf_counter(), time.process_time()
    proof = X.search(job.prep, time_limit, strategy, conflicts,
                     prove_lp=prove == "lp")
    t1, c1 = time.perf_counter(), time.process_time()
    p = job.prep.source  # every example: the rules' coverage as reported
    rows = [int(np.flatnonzero(p.ids == r)[0]) for r in proof.chosen]
    good, bad = p.take(np.array(rows, np.int64)).unpacked()
    w, positive = p.weight, p.positive
    rules = []
    for i, r in enumerate(proof.chosen):
        conds = [space.conditions[j] for j in space.body[r] if j >= 0]
        rules.append(LearnedRule(conditions_text(conds, head, with_var, bias, signature),
                                 int(w[good[i]].sum()), int(w[bad[i]].sum())))
    covered = np.where(positive, good.any(0), True) & ~bad.any(0)
    result = HeadResult(
        head, tuple(rules), int(w[~covered].sum()), int(w.sum()),
        int(w[~covered & positive].sum()), int(w[~covered & ~positive].sum()),
        space_size(bias, head), job.distinct, proof.sizes, proof.cost, proof.bound,
        proof.optimal, proof.proof, proof.pool,
        {**job.seconds, "search": t1 - t0, "search_cpu": c1 - c0,
         **{k: proof.seconds[k] for k in ("cut_lp", "mip") if k in proof.seconds},
         "selection": job.seconds["reduction"] + t1 - t0,
         **{f"proof_{k}": v for k, v in proof.seconds.items()}})
    weak = dict(bias.weak).get(head)
    order = examples.orderings.get(head)
    if weak and order is not None and rules:
        t4 = time.perf_counter()
        cand = np.zeros((len(next(iter(examples.contexts.values()))), n), bool)
        for r in proof.chosen:
            d = np.ones_like(cand)
            for j in space.body[r]:
                if j >= 0:
                    d &= C.condition_table(space.conditions[j], examples.contexts, n)
            cand |= d
        cs, ok, total = S.select_weak(tuple(weak), tuple(dict(bias.weakcond).get(head, ())),
                                      order, examples.contexts, cand)
        result = dataclasses.replace(result, weak=cs, weak_respected=ok, weak_total=total,
                                     seconds={**result.seconds,
                                              "weak": time.perf_counter() - t4})
    return result


def learn_head(examples: ExampleSet, bias: Bias, signature, head: str, with_var: bool,
               time_limit: float = 10.0, strategy: str = "usc", penalty: int | None = 1,
               conflicts: int | None = None, prove: str = "bounds") -> HeadResult:
    """Learns the rules of one head (see the module docstring). `conflicts` caps clingo's
    search per pool (`--solve-limit`): unlike the wall-clock `time_limit`, the result then
    does not depend on the machine's load (for reproducible sweeps)."""
    t0 = time.perf_counter()
    job = prepare_head(examples, bias, signature, head, with_var, penalty)
    left = max(time_limit - (time.perf_counter() - t0), 0.05)
    return finish_head(examples, bias, signature, job, left, strategy, conflicts, prove)


@dataclasses.dataclass(frozen=True)
class LearnResult:
    heads: tuple[HeadResult, ...]
    examples_raw: int
    examples_merged: int
    seconds: dict
    info: dict

    @property
    def uncovered_fraction(self) -> float:
        total = sum(h.total for h in self.heads)
        return sum(h.uncovered for h in self.heads) / total if total else 0.0

    def program(self, var: str = "R") -> str:
        """The learned rules as a rule file, each rule with its coverage as a comment."""
        lines = [(f"% Rules learned by `pomcp-jax learn` (learner version "
                  f"{version.LEARNER_VERSION}; examples of the paper's section 5.2)."),
                 (f"% Examples: {self.examples_raw} raw, {self.examples_merged} merged; "
                 f"non-covered: {100 * self.uncovered_fraction:.1f} % of the weight."), ""]
        for h in self.heads:
            lines.append(f"% ---- {h.head}: {h.uncovered}/{h.total} examples not covered "
                         f"({h.positives_uncovered} positive, {h.counterexamples_uncovered} "
                         f"counter); |S_M| = {h.space}")
            lines.append("% candidates: " + " -> ".join(f"{k} {v}" for k, v in h.sizes.items())
                         + f"; {'MIP' if 'mip' in h.seconds else 'clingo'} pool {h.pool}")
            how = " by HiGHS's branch and bound" if h.proof == "mip" else ""
            status = (f"optimal: true (cost {h.cost}, proven over the whole space{how})"
                      if h.optimal else f"optimal: false (cost {h.cost}, lower bound "
                      f"{h.bound}, gap {h.gap})")
            lines.append(f"% {status}; seconds: " + ", ".join(
                f"{k} {h.seconds[k]:.2f}" for k in STAGES if k in h.seconds))
            as_choice = bool(h.weak)
            for r in h.rules:
                lines.append(f"% covers {r.covers}, violates {r.violates}")
                text = r.text
                if as_choice:
                    text = text.replace(f"{h.head}({var}) :-", f"cand_{h.head}({var}) :-", 1)
                    if text.startswith(f"{h.head}({var})."):
                        text = f"cand_{h.head}({var}) :- guess({var},_)."
                lines.append(text)
            if as_choice:
                lines.append(f"% weak constraints: {h.weak_respected}/{h.weak_total} ordering "
                             "examples respected")
                lines.append(f"1 {{ {h.head}({var}) : cand_{h.head}({var}) }} 1 :- "
                             f"cand_{h.head}(_).")
                lines += [c.text(h.head, var) for c in h.weak]
            lines.append("")
        return "\n".join(lines)

    def report(self) -> dict:
        return {"learner_version": version.LEARNER_VERSION,
                "examples_raw": self.examples_raw, "examples_merged": self.examples_merged,
                "uncovered_fraction": self.uncovered_fraction, "seconds": self.seconds,
                "info": self.info,
                "heads": {h.head: {**{k: v for k, v in dataclasses.asdict(h).items()
                                      if k not in ("rules", "weak")}, "gap": h.gap,
                                   "rules": [dataclasses.asdict(r) for r in h.rules],
                                   "weak": [c.text(h.head) for c in h.weak]}
                          for h in self.heads}}


def learn(examples: ExampleSet, bias: Bias, signature, time_limit: float = 10.0,
          strategy: str = "usc", penalty: int | None = 1,
          progress=None, example_seconds: float = 0.0, workers: int = 2,
          budget: float | None = None, conflicts: int | None = None,
          prove: str = "bounds") -> LearnResult:
    """Learns every head of the bias from `examples`; `progress(head_result)` per task.

    Two passes: every head is prepared (coverage and the exact reductions), then searched,
    the heads with the fewest candidates left first: they are the ones a proof is in reach
    of. `budget` (seconds, optional) bounds the search pass: each head, when it starts, gets
    `time_limit` or its share of what is left (left * workers / heads not started), so heads
    that prove their optimum early leave time to the hard ones.

    Head tasks are independent (the paper's assumption), so `workers` threads run them side
    by side: numpy's bit operations and clingo's search release the GIL, so two threads use
    two cores without pickling the examples to other processes. Results keep bias order."""
    jobs = [(head, with_var) for head, with_var in bias.heads
            if head in examples.tasks and len(examples.tasks[head].weight)]
    t0 = time.perf_counter()
    threads = concurrent.futures.ThreadPoolExecutor(max(workers, 1))
    with threads:
        tasks = list(threads.map(
            lambda job: prepare_head(examples, bias, signature, job[0], job[1], penalty),
            jobs))
        t1 = time.perf_counter()
        lock, started = threading.Lock(), [0]

        def one(job: HeadTask) -> HeadResult:
            limit = time_limit
            if budget is not None:
                with lock:
                    waiting = len(tasks) - started[0]
                    started[0] += 1
                left = budget - (time.perf_counter() - t1)
                limit = max(0.1, min(time_limit, left * min(workers, waiting) / waiting))
            result = finish_head(examples, bias, signature, job, limit, strategy, conflicts,
                                 prove)
            if progress:
                with lock:
                    progress(result)
            return result

        easy_first = sorted(tasks, key=lambda job: job.prep.left)
        done = {h.head: h for h in threads.map(one, easy_first)}
    heads = [done[job.head] for job in tasks]
    seconds = {"examples": example_seconds, "prepare_wall": t1 - t0}
    for stage in STAGES + ("space_cpu", "coverage_cpu", "reduction_cpu", "search_cpu"):
        seconds[stage] = sum(h.seconds.get(stage, 0.0) for h in heads)
    seconds["heads_wall"] = time.perf_counter() - t0  # < the stage sum with workers > 1
    return LearnResult(tuple(heads), examples.raw_examples, examples.merged_examples,
                       seconds, examples.info)


def learn_rules(traces, signature, bias, select: str = "above-mean",
                quantile: float | None = None, fraction: float = 1.0, seed: int = 0,
                **options) -> LearnResult:
    """The learner's entry point: a trace file (path or `Traces`) and a bias (path or
    `Bias`) -> learned rules (`LearnResult.program()` is the rule file text).

    `select`/`quantile`/`fraction`/`seed` choose the examples as `build_examples`; the other
    options go to `learn` (time_limit, budget, strategy, penalty, workers)."""
    from pomcp_jax.learn.examples import build_examples
    from pomcp_jax.learn.space import load_bias
    from pomcp_jax.traces import Traces, load_traces

    t0 = time.perf_counter()
    if not isinstance(traces, Traces):
        traces = load_traces(traces)
    if not isinstance(bias, Bias):
        bias = load_bias(bias, signature)
    examples = build_examples(traces, signature, select, quantile, fraction, seed)
    return learn(examples, bias, signature, example_seconds=time.perf_counter() - t0,
                 **options)
