"""A trace file -> a rule file: the learner's inputs built from the file, the learned
program checked and written, and its distance to a reference rule file.

`pomcp-jax learn` is a thin layer over `learn_rule_file`; so are a sweep's learned rule sets
and its learn cells (the paper's robustness study, Fig. 4a/b).
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable

from pomcp_jax.learn.examples import ExampleSet, build_examples
from pomcp_jax.learn.learner import HeadResult, LearnResult, learn
from pomcp_jax.learn.space import Bias, load_bias

STRATEGIES = ("bb", "usc")
PROVE = ("bounds", "lp")  # how heads left open are proven (LearnOptions.prove)
# Without a conflict limit the search pass gets this many seconds for all heads together,
# so that a whole `pomcp-jax learn` takes under 10 s.
DEFAULT_BUDGET = 3.0


@dataclasses.dataclass(frozen=True)
class LearnOptions:
    """How the examples are chosen and the rules searched for.

    Attributes:
      select: "above-mean", "below-mean" or "all" episodes (by discounted return).
      quantile: keep the episodes at or above this return quantile instead.
      fraction: share of the selected steps kept (drawn with `seed`), for Fig. 4a/b.
      bias: the mode bias file; None means rules/<domain>.bias.
      max_body: conditions per rule; None means the bias's own.
      time_limit: selection seconds per head at most.
      time_budget: search seconds for all heads together; None means DEFAULT_BUDGET, or no
        budget with a `conflict_limit` (whose results must not depend on load).
      conflict_limit: clingo conflicts per candidate pool: a load-independent limit.
      strategy: clingo's --opt-strategy for the candidate pools ("usc" also proves a lower
        bound when stopped).
      penalty: ILASP's objective penalty * uncovered + length; 0 is lexicographic
        (coverage first, then length).
      workers: head tasks learned side by side, in threads.
      prove: "bounds" (the exact reductions' bounds and clingo) or "lp": then, on each head
        they leave open, the cut LP (`learn.cut_lp`), reduced-cost fixing and, on the
        candidates it keeps, HiGHS's branch and bound (`learn.mip`; highspy, the `prove`
        extra, which also keeps the LP's basis between rounds) or else clingo, within the
        head's time limit (minutes on the issue's trace: give it a generous time limit and
        budget).
    """

    select: str = "above-mean"
    quantile: float | None = None
    fraction: float = 1.0
    seed: int = 0
    bias: str | None = None
    max_body: int | None = None
    time_limit: float = 10.0
    time_budget: float | None = None
    conflict_limit: int | None = None
    strategy: str = "usc"
    penalty: int = 1
    workers: int = 2
    prove: str = "bounds"

    @property
    def budget(self) -> float | None:
        if self.time_budget is not None:
            return self.time_budget
        return None if self.conflict_limit else DEFAULT_BUDGET


@dataclasses.dataclass(frozen=True)
class TrainingData:
    """What the learner learns from: the traces' domain, the examples and the bias."""

    traces: object  # pomcp_jax.traces.Traces
    domain: object  # pomcp_jax.domain.Domain
    examples: ExampleSet
    bias: Bias
    bias_path: str
    seconds: float  # reading the traces and building the examples


@dataclasses.dataclass(frozen=True)
class LearnedRules:
    """The outcome of `learn_rule_file`: the rule file's text and the JSON-ready report
    (`LearnResult.report()` plus bias, traces and, with a reference, the rule distance)."""

    path: str
    text: str
    result: LearnResult
    report: dict

    @property
    def distance_normalized(self) -> float | None:
        return self.report.get("distance_normalized")


def training_data(traces_path: str, options: LearnOptions, domain_name: str | None = None
                  ) -> TrainingData:
    """The examples and bias of the trace file at `traces_path`, for its domain or for
    `domain_name` (registered or `package.module:factory`; ValueError when the file holds
    another domain)."""
    from pomcp_jax import shipped
    from pomcp_jax.traces import domain_of, load_traces

    t0 = time.perf_counter()
    traces = load_traces(traces_path)
    try:
        domain = domain_of(traces, domain_name)
    except ValueError as error:
        raise ValueError(f"{traces_path}: {error}") from None
    examples = build_examples(traces, domain.signature, options.select, options.quantile,
                              options.fraction, options.seed)
    seconds = time.perf_counter() - t0
    bias_path = options.bias or os.path.join("rules", f"{traces.domain}.bias")
    bias = load_bias(shipped.find(bias_path), domain.signature, options.max_body)
    return TrainingData(traces=traces, domain=domain, examples=examples, bias=bias,
                        bias_path=bias_path, seconds=seconds)


def learn_rule_file(traces_path: str, out: str, options: LearnOptions = LearnOptions(), *,
                    domain_name: str | None = None, reference: str | None = None,
                    consts: dict[str, int] | None = None,
                    on_examples: Callable[[TrainingData], None] | None = None,
                    progress: Callable[[HeadResult], None] | None = None) -> LearnedRules:
    """Learns rules from the trace file at `traces_path` and writes them to `out`.

    The program is compiled before it is written (the output must be a rule file the planner
    accepts). `reference` (a rule file, with its `consts`) adds the rule distance to it to
    the report. `on_examples(data)` is called once the examples are built, `progress(head)`
    as each head is learned. Raises ValueError for unusable inputs.
    """
    from pomcp_jax.asp import compile_rules

    data = training_data(traces_path, options, domain_name)
    if on_examples:
        on_examples(data)
    signature = data.domain.signature
    result = learn(data.examples, data.bias, signature, options.time_limit, options.strategy,
                   options.penalty or None, progress, example_seconds=data.seconds,
                   workers=options.workers, budget=options.budget,
                   conflicts=options.conflict_limit, prove=options.prove)
    text = result.program()
    compile_rules(text, signature)
    directory = os.path.dirname(out)
    if directory:
        os.makedirs(directory, exist_ok=True)
    with open(out, "w") as f:
        f.write(text)
    report = {**result.report(), "bias": data.bias_path, "traces": traces_path}
    if reference:
        report.update(rule_distance(text, reference, consts))
    return LearnedRules(path=out, text=text, result=result, report=report)


def rule_distance(text: str, reference: str, consts: dict[str, int] | None = None) -> dict:
    """The distance of the rules `text` to the rule file `reference`: per head
    (`distance`), in all (`distance_total`) and over the reference's size
    (`distance_normalized`, the paper's Fig. 4b)."""
    from pomcp_jax.asp import parse_file
    from pomcp_jax.learn.distance import distance

    per_head = distance(text, parse_file(reference, consts))
    total = sum(d["distance"] for d in per_head.values())
    size = sum(d["reference_size"] for d in per_head.values())
    return {"distance": per_head, "distance_total": total,
            "distance_normalized": total / size if size else 0.0}
