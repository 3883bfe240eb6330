"""The learning pipeline: examples -> space -> coverage -> selection -> a rule file.

One task per head predicate (the paper's independence assumption: each action's rules are
learned apart), run in `workers` threads. Candidates with identical coverage collapse to the
shortest and candidates that cannot pay for their length are dropped (both exact); clingo
then sees anytime pools of the best remaining candidates by single-rule gain (100, 200, up
to `max_candidates`), each warm-started from the last best, so the report says "optimal over
the K best candidates" or "best found" -- never more than was proven. Limits: `time_limit`
per head (wall clock), `budget` for all heads, or `conflicts` (load-independent).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import threading
import time

import numpy as np

from pomcp_jax.learn import coverage as C
from pomcp_jax.learn import select as S
from pomcp_jax.learn.examples import ExampleSet
from pomcp_jax.learn.space import Bias, build_space, conditions_text, space_size


@dataclasses.dataclass(frozen=True)
class LearnedRule:
    text: str
    covers: int  # weight of examples it derives correctly and does not violate
    violates: int  # weight of examples it derives an excluded atom of


@dataclasses.dataclass(frozen=True)
class HeadResult:
    """One head's learning task. Weights are merged-example weights (= raw examples).

    uncovered/total: example weight not covered / all; space: |S_M|; distinct: candidates
    left after collapsing identical coverage and dropping those that cannot pay for their
    length; considered: the candidates of the last pool clingo was given; optimal: clingo
    proved the optimum over those; pruned: considered < distinct (optimal only over them);
    seconds: wall (and *_cpu process CPU) seconds per stage.
    """

    head: str
    rules: tuple[LearnedRule, ...]
    uncovered: int
    total: int
    positives_uncovered: int
    counterexamples_uncovered: int
    space: int
    distinct: int
    considered: int
    optimal: bool
    pruned: bool
    seconds: dict
    weak: tuple = ()
    weak_respected: int = 0
    weak_total: int = 0


def learn_head(examples: ExampleSet, bias: Bias, signature, head: str, with_var: bool,
               time_limit: float = 10.0, max_candidates: int = 300,
               strategy: str = "bb", penalty: int | None = 1,
               conflicts: int | None = None) -> HeadResult:
    """Learns the rules of one head (see the module docstring). `conflicts` caps clingo's
    search per pool (`--solve-limit`): unlike the wall-clock `time_limit`, the result then
    does not depend on the machine's load (for reproducible sweeps)."""
    task = examples.tasks[head]
    n = dict(signature.entities)[bias.entity] if bias.entity else 1
    t0, c0 = time.perf_counter(), time.process_time()
    space = build_space(bias, head, with_var)
    t1, c1 = time.perf_counter(), time.process_time()
    cov = C.coverage(space, task, examples, n)
    keep = C.collapse(space, cov)
    t2, c2 = time.perf_counter(), time.process_time()
    positive = task.inc >= 0
    w = task.weight
    planes = C.weight_planes(w)
    undisputed = C.popcount_weight(cov.pos[keep] & ~cov.bad[keep], planes)
    if penalty is not None:  # exact: a rule that cannot pay for its length is never needed
        pays = penalty * undisputed >= space.length[keep]
        keep, undisputed = keep[pays], undisputed[pays]
    gain = undisputed - C.popcount_weight(cov.bad[keep] & C.pack(~positive), planes)
    distinct = len(keep)
    pruned = len(keep) > max_candidates
    # Anytime candidate pools: the best candidates by single-rule gain, 100 first (proven in
    # a blink), then doubled up to max_candidates, each round starting from the last best.
    # Rank alone is a poor guide (a rule can rank low yet pair well), so a larger pool often
    # finds a better hypothesis; `considered` is the last pool tried, `optimal` says whether
    # its optimum was proven (within the head's time limit).
    ranked = keep[np.lexsort((space.length[keep], -gain))]
    deadline = time.perf_counter() + time_limit
    sizes = sorted({min(k, len(ranked)) for k in (100, 200, max_candidates)
                    if k <= max_candidates} | {min(max_candidates, len(ranked))})
    sel, best_keep, considered, proven = None, keep[:0], 0, False
    for k in sizes:
        left = deadline - time.perf_counter()
        if sel is not None and left <= 0.05:
            break
        pool = np.sort(ranked[:k])
        sub = C.Coverage(cov.pos[pool], cov.bad[pool], cov.num_examples)
        pos, bad = sub.unpack("pos"), sub.unpack("bad")
        start = tuple(int(i) for i in np.flatnonzero(np.isin(pool, best_keep)))
        trial = S.select(pos, bad, positive, w, space.length[pool], time_limit=max(left, 0.05),
                         strategy=strategy, penalty=penalty, start=start,
                         clingo_args=(f"--solve-limit={conflicts}",) if conflicts else ())
        sel, best_keep = trial, pool[list(trial.chosen)]
        considered, proven = k, trial.optimal
    keep = pool
    pruned = pruned or considered < distinct
    sel = dataclasses.replace(sel, optimal=proven)
    t3, c3 = time.perf_counter(), time.process_time()
    chosen = [int(keep[i]) for i in sel.chosen]
    rules = []
    for i, r in zip(sel.chosen, chosen):
        conds = [space.conditions[j] for j in space.body[r] if j >= 0]
        rules.append(LearnedRule(conditions_text(conds, head, with_var, bias, signature),
                                 int(w[pos[i] & ~bad[i]].sum()), int(w[bad[i]].sum())))
    covered_pos = pos[list(sel.chosen)].any(0) if sel.chosen else np.zeros(len(w), bool)
    viol = bad[list(sel.chosen)].any(0) if sel.chosen else np.zeros(len(w), bool)
    covered = np.where(positive, covered_pos, True) & ~viol
    result = HeadResult(
        head, tuple(rules), int(w[~covered].sum()), int(w.sum()),
        int(w[~covered & positive].sum()), int(w[~covered & ~positive].sum()),
        space_size(bias, head), distinct,
        considered, sel.optimal, pruned,
        # *_cpu: process CPU seconds (all threads: per stage only with workers=1)
        {"space": t1 - t0, "coverage": t2 - t1, "selection": t3 - t2,
         "space_cpu": c1 - c0, "coverage_cpu": c2 - c1, "selection_cpu": c3 - c2})
    weak = dict(bias.weak).get(head)
    order = examples.orderings.get(head)
    if weak and order is not None and rules:
        t4 = time.perf_counter()
        cand = np.zeros((len(next(iter(examples.contexts.values()))), n), bool)
        for r in chosen:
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
        lines = ["% Rules learned by `pomcp-jax learn` (examples of the paper's section 5.2).",
                 (f"% Examples: {self.examples_raw} raw, {self.examples_merged} merged; "
                 f"non-covered: {100 * self.uncovered_fraction:.1f} % of the weight."), ""]
        for h in self.heads:
            status = "optimal" if h.optimal else "best found"
            if h.pruned:
                status += f" over the {h.considered} best candidates"
            lines.append(f"% ---- {h.head}: {h.uncovered}/{h.total} examples not covered "
                         f"({h.positives_uncovered} positive, {h.counterexamples_uncovered} "
                         f"counter); |S_M| = {h.space}; {status}")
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
        return {"examples_raw": self.examples_raw, "examples_merged": self.examples_merged,
                "uncovered_fraction": self.uncovered_fraction, "seconds": self.seconds,
                "info": self.info,
                "heads": {h.head: {**{k: v for k, v in dataclasses.asdict(h).items()
                                      if k not in ("rules", "weak")},
                                   "rules": [dataclasses.asdict(r) for r in h.rules],
                                   "weak": [c.text(h.head) for c in h.weak]}
                          for h in self.heads}}


def learn(examples: ExampleSet, bias: Bias, signature, time_limit: float = 10.0,
          max_candidates: int = 300, strategy: str = "bb", penalty: int | None = 1,
          progress=None, example_seconds: float = 0.0, workers: int = 2,
          budget: float | None = None, conflicts: int | None = None) -> LearnResult:
    """Learns every head of the bias from `examples`; `progress(head_result)` per task.

    `budget` (seconds, optional) bounds the whole call: each head, when it starts, gets
    `time_limit` or its share of what is left (left * workers / heads not started), so easy
    heads that prove their optimum early leave time to the hard ones.

    Head tasks are independent (the paper's assumption), so `workers` threads run them side
    by side: numpy's bit operations and clingo's search release the GIL, so two threads use
    two cores without pickling the examples to other processes. Results keep bias order."""
    jobs = [(head, with_var) for head, with_var in bias.heads
            if head in examples.tasks and len(examples.tasks[head].weight)]

    t0 = time.perf_counter()
    lock, started = threading.Lock(), [0]

    def one(job):
        limit = time_limit
        if budget is not None:
            with lock:
                waiting = len(jobs) - started[0]
                started[0] += 1
            left = budget - (time.perf_counter() - t0)
            # coverage and grounding take about a third of a head's time: keep it aside
            limit = max(0.1, min(time_limit, 0.67 * left * min(workers, waiting) / waiting))
        return learn_head(examples, bias, signature, job[0], job[1], limit,
                          max_candidates, strategy, penalty, conflicts)

    if workers > 1 and len(jobs) > 1:
        with concurrent.futures.ThreadPoolExecutor(workers) as pool:
            futures = [pool.submit(one, job) for job in jobs]
            heads = []
            for f in futures:
                heads.append(f.result())
                if progress:
                    progress(heads[-1])
    else:
        heads = []
        for job in jobs:
            heads.append(one(job))
            if progress:
                progress(heads[-1])
    seconds = {"examples": example_seconds}
    for stage in ("space", "coverage", "selection", "weak", "space_cpu", "coverage_cpu",
                  "selection_cpu"):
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
    options go to `learn` (time_limit, max_candidates, strategy, penalty, workers)."""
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
