"""The reference semantics (clingo) and the check that the compiled mask agrees with it.

A rule file means the shown action atoms that are brave consequences of the optimal answer
sets of the rules with the context, set as a host sets it (`host`: declared externals, the
facts reading for undeclared features). `verify_rules` runs clingo that way (`ClingoEngine`)
and the compiled mask over many contexts and reports every disagreement with the context
that shows it; zero disagreements is the only passing result.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
from collections.abc import Callable

import clingo
import numpy as np

from pomcp_jax.asp import host
from pomcp_jax.asp.clingo_engine import ClingoEngine
from pomcp_jax.asp.compile import CompiledRules, compile_rules
from pomcp_jax.asp.host import suggested_from_atoms
from pomcp_jax.asp.parse import Consts, Program
from pomcp_jax.domain import Signature


def context_facts(features, signature: Signature) -> str:
    """ASP facts for one unbatched context, e.g. `guess(0,70). sampled(2). at_station.`"""
    sizes = dict(signature.entities)
    out = []
    for pred in signature.features:
        arr = np.asarray(features[pred.name])
        for index in itertools.product(*(range(sizes[d]) for d in pred.args)):
            args = [str(i) for i in index]
            if pred.value is not None:
                args.append(str(int(arr[index])))
            elif not bool(arr[index]):
                continue
            out.append(f"{pred.name}({','.join(args)})." if args else f"{pred.name}.")
    return " ".join(out)


def random_contexts(signature: Signature, n: int, seed: int) -> dict[str, np.ndarray]:
    """`n` contexts drawn uniformly from the signature's ranges (leading axis n, numpy).

    Functional features get a value uniform over their range per entity tuple, boolean ones a
    fair coin. Features are drawn independently (e.g. `min_dist` need not match `dist`): the
    verifier checks the compiler against clingo on any context, consistent or not.
    """
    rng = np.random.default_rng(seed)
    sizes = dict(signature.entities)
    values = dict(signature.values)
    out = {}
    for pred in signature.features:
        shape = (n,) + tuple(sizes[d] for d in pred.args)
        if pred.value is None:
            out[pred.name] = rng.random(shape) < 0.5
        else:
            out[pred.name] = rng.choice(np.asarray(values[pred.value], np.int32), size=shape)
    return out


def clingo_brave(program: str | Program, facts: str, shown: bool = False
                 ) -> set[clingo.Symbol] | None:
    """The brave consequences of the optimal answer sets of the program grounded with the
    context as facts (a fresh Control); all atoms, or with `shown` clingo's output (`#show`).
    None when unsat. This is the facts reading of a context, for tests; `verify_rules` uses
    the host's reading (`ClingoEngine`: declared externals, one grounding)."""
    options = ("--opt-mode=optN", "--enum-mode=brave", "--models=0")
    if isinstance(program, Program):
        ctl = host.control(program, options)
    else:
        ctl = clingo.Control(["--warn=none", *options])
        ctl.add("base", [], program)
    ctl.add("base", [], facts)
    ctl.ground([("base", [])])
    found: list[tuple[bool, list[clingo.Symbol]]] = []

    def on_model(model: clingo.Model) -> None:
        found.append((model.optimality_proven or not model.cost,
                      model.symbols(shown=True) if shown else model.symbols(atoms=True)))

    ctl.solve(on_model=on_model)
    proven = [atoms for ok, atoms in found if ok]
    return set(proven[-1]) if proven else None


def clingo_suggested(program: str | Program, facts: str, signature: Signature) -> set[int]:
    """Brave-optimal shown action indices of rules + facts, by clingo (a fresh Control)."""
    return suggested_from_atoms(clingo_brave(program, facts, shown=True), signature)


@dataclasses.dataclass(frozen=True)
class Disagreement:
    """One context where the compiled mask and clingo differ."""

    index: int
    facts: str
    compiled: tuple[int, ...]
    clingo: tuple[int, ...]


@dataclasses.dataclass(frozen=True)
class VerifyReport:
    checked: int
    disagreements: int
    examples: tuple[Disagreement, ...]

    @property
    def ok(self) -> bool:
        return self.disagreements == 0

    def text(self, action_names: tuple[str, ...] | None = None) -> str:
        def names(actions):
            if action_names is None:
                return "{" + ", ".join(map(str, actions)) + "}"
            return "{" + ", ".join(f"{a}:{action_names[a]}" if a < len(action_names)
                                   else str(a) for a in actions) + "}"

        lines = [f"contexts checked: {self.checked}", f"disagreements: {self.disagreements}"]
        for d in self.examples:
            lines.append(f"context {d.index}: {d.facts}")
            lines.append(f"  compiled: {names(d.compiled)}")
            lines.append(f"  clingo:   {names(d.clingo)}")
        return "\n".join(lines)


def verify_rules(rules: str | os.PathLike | Program | CompiledRules, signature: Signature,
                 contexts: dict[str, np.ndarray], max_examples: int = 5,
                 consts: Consts = None, progress: Callable[[int, int], None] | None = None
                 ) -> VerifyReport:
    """Compare the compiled mask with clingo on every context (leading axis of `contexts`).

    clingo is used as a host uses it (`ClingoEngine`): the file is grounded once and each
    context is set through externals, so a context costs one solve, not one grounding.
    `progress(done, total)` is called every few hundred contexts and at the end.
    """
    compiled = rules if isinstance(rules, CompiledRules) else compile_rules(
        rules, signature, consts=consts)
    engine = ClingoEngine(compiled.program, signature, compiled.num_actions)
    mask = np.asarray(compiled.mask(contexts, xp=np))
    examples, bad = [], 0
    total = mask.shape[0]
    for i in range(total):
        one = {k: v[i] for k, v in contexts.items()}
        want = set(np.flatnonzero(engine(one)).tolist())
        got = set(np.flatnonzero(mask[i]).tolist())
        if got != want:
            bad += 1
            if len(examples) < max_examples:
                examples.append(Disagreement(i, context_facts(one, signature),
                                             tuple(sorted(got)), tuple(sorted(want))))
        if progress is not None and ((i + 1) % 250 == 0 or i + 1 == total):
            progress(i + 1, total)
    return VerifyReport(total, bad, tuple(examples))


@dataclasses.dataclass(frozen=True)
class FileCheck:
    """The outcome of `verify_file`: the report, and which contexts were checked."""

    rules: str  # the rule file
    domain: str
    contexts: str  # e.g. "random contexts: 500 (seed 0)"
    report: VerifyReport

    @property
    def ok(self) -> bool:
        return self.report.ok

    def text(self, action_names: tuple[str, ...] | None = None) -> str:
        """What `pomcp-jax verify` prints: the file, the contexts, then the report."""
        return (f"rules: {self.rules}; domain: {self.domain}; {self.contexts}\n"
                + self.report.text(action_names))


def verify_file(rules: str, domain, *, random: int = 1000, seed: int = 0,
                traces: str | None = None, consts: Consts = None, max_examples: int = 5,
                on_compiled: Callable[[CompiledRules], None] | None = None,
                progress: Callable[[int, int], None] | None = None) -> FileCheck:
    """Checks the rule file `rules` for `domain` against clingo on `random` random contexts
    (drawn with `seed`) and, with `traces`, on every distinct context of that trace file.

    `on_compiled(compiled)` is called once the file is compiled, `progress(done, total)` as
    contexts are checked. Raises ValueError for a domain without a feature map or a file
    outside the supported fragment."""
    signature = domain.signature
    if signature is None:
        raise ValueError(f"domain {domain.name!r} has no feature signature (no rules apply)")
    if random < 0:
        raise ValueError("random contexts must be >= 0")
    compiled = compile_rules(rules, signature, num_actions=domain.num_actions, consts=consts)
    if on_compiled:
        on_compiled(compiled)
    contexts = random_contexts(signature, random, seed)
    source = f"random contexts: {random} (seed {seed})"
    if traces is not None:
        from pomcp_jax.traces import trace_contexts

        traced = trace_contexts(traces, signature, domain.name)
        contexts = {k: np.concatenate([v, traced[k].astype(v.dtype)])
                    for k, v in contexts.items()}
        source += f"; distinct trace contexts: {len(next(iter(traced.values())))}"
    report = verify_rules(compiled, signature, contexts, max_examples=max_examples,
                          progress=progress)
    return FileCheck(rules=rules, domain=domain.name, contexts=source, report=report)


SUGGESTS_NOTHING = "the rules suggest no action in any context (no shown action atom is ever " \
    "derived)"
PREPLAN_CONTEXTS = 300  # random contexts checked before planning (well under a second)


def check_before_planning(compiled: CompiledRules, contexts: int = PREPLAN_CONTEXTS,
                          seed: int = 0) -> None:
    """Refuse (ValueError, one line) rules that suggest nothing or that clingo disagrees
    with on any of `contexts` random contexts, naming the first such context."""
    file = compiled.program.file
    if compiled.suggests_nothing:
        raise ValueError(f"{file}: {SUGGESTS_NOTHING}, so a rule prior would do nothing")
    signature = compiled.signature
    report = verify_rules(compiled, signature, random_contexts(signature, contexts, seed),
                          max_examples=1)
    if not report.ok:
        d = report.examples[0]
        raise ValueError(f"{file}: the compiled mask disagrees with clingo on "
                         f"{report.disagreements} of {report.checked} random contexts, e.g. "
                         f"{d.facts} (compiled {set(d.compiled) or '{}'}, clingo "
                         f"{set(d.clingo) or '{}'}); refusing to plan with it "
                         "(`pomcp-jax verify` lists them; --no-verify skips this check)")
