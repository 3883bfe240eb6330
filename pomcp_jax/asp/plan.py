"""The compiled plan: steps of array expressions, and their evaluation with numpy,
jax.numpy or `unrolled` (see `compile` for the semantics and what compiles).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax.numpy as jnp
import numpy as np

from pomcp_jax.asp import expr as E
from pomcp_jax.asp import host, select, unrolled
from pomcp_jax.asp.parse import (
    Loc,
    Program,
)
from pomcp_jax.domain import Signature

Key = tuple[str, int]


def key_text(key: Key) -> str:
    return f"{key[0]}/{key[1]}"


# ---- the compiled plan -------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RuleStep:
    """`table[key] |= place(body)`: one normal rule (or one choice element's candidates)."""

    key: Key
    frame: E.Frame
    body: E.Expr
    head: tuple[Any, ...]  # E.Ax | int per head argument
    loc: Loc


@dataclasses.dataclass(frozen=True)
class CostStep:
    """The cost at one level of choosing each atom of `key`: `place(where(body, weight))`."""

    key: Key
    level: int
    frame: E.Frame
    body: E.Expr  # Where(...) over the frame
    head: tuple[Any, ...]
    loc: Loc


@dataclasses.dataclass(frozen=True)
class ChoiceStep:
    """One choice rule: candidates, forbidden atoms, costs and bounds -> brave chosen tables."""

    keys: tuple[Key, ...]
    sizes: tuple[tuple[int, ...], ...]
    candidates: tuple[RuleStep, ...]
    forbidden: tuple[RuleStep, ...]
    costs: tuple[CostStep, ...]
    levels: tuple[int, ...]  # highest priority first
    body: tuple[E.Frame, E.Expr] | None
    lower: int
    upper: int | None
    loc: Loc


@dataclasses.dataclass(frozen=True)
class UnsatStep:
    """A context-only integrity constraint: when its body holds, there is no answer set."""

    frame: E.Frame
    body: E.Expr
    loc: Loc


@dataclasses.dataclass(frozen=True)
class CompiledRules:
    """A rule program compiled against a domain signature.

    `mask` and `derived` are pure functions of the feature arrays (jittable, vmappable); with
    leading batch axes on the features (`guess: int32[..., M]`) they return `bool[..., A]`
    and `bool[..., dims]`. `xp=numpy` evaluates the same plan without JAX (fast for
    verification on many contexts).
    """

    signature: Signature
    program: Program
    num_actions: int
    tables: tuple[tuple[Key, tuple[int, ...]], ...]
    steps: tuple[Any, ...]  # RuleStep | ChoiceStep, in evaluation order
    unsat: tuple[UnsatStep, ...]
    actions: tuple[tuple[Key, int, bool], ...]  # (key, action index, offset_arg)
    # declared #external groundings per feature (see `host`); absent: every atom can be true
    declared: tuple[tuple[str, np.ndarray], ...] = ()

    @property
    def suggests_nothing(self) -> bool:
        """No shown action atom is ever derived: the mask is all False in every context."""
        return not self.actions

    def mask(self, features, xp=jnp):
        """Suggested actions: `bool[..., A]` for features with leading batch axes `...`.

        With jax.numpy and one context (no batch axes, as inside a search, vmapped or not),
        the plan is traced element by element (`unrolled`), which XLA fuses into a few
        kernels instead of one per reduction.
        """
        if xp is jnp and not _batch_shape(self.signature, features):
            return unrolled.to_jax(self.evaluate(features, unrolled)[0], bool)
        return self.evaluate(features, xp)[0]

    def derived(self, features, xp=jnp) -> dict[str, Any]:
        """Brave derived/chosen/action atoms as tables `bool[..., dims]` (for explanations)."""
        return self.evaluate(features, xp)[1]

    def fired(self, features) -> list[tuple[Loc, str, list[tuple[int, ...]]]]:
        """For one unbatched context (numpy): every rule that derived something.

        Returns `(location, head predicate, [entity index tuples derived])` per firing rule,
        in evaluation order (rules after a choice see the brave chosen atoms).
        """
        record: list = []
        self.evaluate({k: np.asarray(v)[None] for k, v in features.items()}, np, record)
        out = []
        for step, placed in record:
            hits = [tuple(int(i) for i in idx) for idx in np.argwhere(np.asarray(placed)[0])]
            if hits:
                out.append((step.loc, step.key[0], hits))
        return out

    def evaluate(self, features, xp=jnp, record: list | None = None):
        """`(mask bool[..., A], {predicate: bool[..., dims]})` in one pass.

        With `record` (a list), each normal rule's own derivations are appended to it as
        `(RuleStep, bool[batch, dims])` (for explanations).
        """
        batch_shape, flat = _flatten(self.signature, features, xp)
        for name, table in self.declared:
            flat[host.DECLARED + name] = _declared(self.signature.feature(name),
                                                   self.signature, flat[name], table, xp)
        env = E.Env(xp, flat, {}, math.prod(batch_shape))
        sizes = dict(self.tables)
        for key, shape in self.tables:
            env.tables[key] = xp.zeros((env.batch,) + shape, dtype=bool)
        unsat = xp.zeros((env.batch,), dtype=bool)
        for step in self.steps:
            if isinstance(step, RuleStep):
                placed = _run_rule(env, step, sizes)
                env.tables[step.key] = xp.logical_or(env.tables[step.key], placed)
                if record is not None:
                    record.append((step, placed))
            else:
                chosen, infeasible = select.run_choice(env, step, sizes)
                env.tables.update(chosen)
                unsat = xp.logical_or(unsat, infeasible)
        for step in self.unsat:
            hit = E.place(env, step.frame, step.body.eval(env, step.frame), (), (), "any")
            unsat = xp.logical_or(unsat, hit)
        ok = xp.logical_not(unsat)
        columns: list[list[Any]] = [[] for _ in range(self.num_actions)]
        for key, action, offset in self.actions:
            table = env.tables[key]
            if offset:
                per = xp.any(table, axis=tuple(range(2, table.ndim))) if table.ndim > 2 else table
                for i in range(per.shape[1]):
                    columns[action + i].append(per[:, i])
            else:
                columns[action].append(xp.any(xp.reshape(table, (env.batch, -1)), axis=1)
                                       if table.ndim > 1 else table)
        false = xp.zeros((env.batch,), dtype=bool)
        cols = [_any_of(xp, c, false) for c in columns]
        mask = xp.logical_and(xp.stack(cols, axis=1), ok[:, None])
        names = _table_names([k for k, _ in self.tables])
        derived = {names[k]: xp.reshape(xp.logical_and(
            env.tables[k], xp.reshape(ok, (env.batch,) + (1,) * len(shape))),
            batch_shape + shape) for k, shape in self.tables}
        return xp.reshape(mask, batch_shape + (self.num_actions,)), derived

    def describe(self) -> str:
        """The compiled form, one block per rule: which array expression each rule became."""
        return describe(self)


def _any_of(xp, items, false):
    out = false
    for item in items:
        out = xp.logical_or(out, item)
    return out


def _table_names(keys: list[Key]) -> dict[Key, str]:
    count: dict[str, int] = {}
    for name, _ in keys:
        count[name] = count.get(name, 0) + 1
    return {k: k[0] if count[k[0]] == 1 else key_text(k) for k in keys}


def _batch_shape(signature: Signature, features) -> tuple[int, ...]:
    """The leading axes of the features beyond their entity arguments (taken from the first)."""
    for pred in signature.features:
        if pred.name in features:
            shape = np.shape(features[pred.name])
            return tuple(shape[:len(shape) - len(pred.args)])
    return ()


def _flatten(signature: Signature, features, xp):
    batch_shape = _batch_shape(signature, features)
    flat = {}
    for pred in signature.features:
        if pred.name in features:
            arr = xp.asarray(features[pred.name])
            flat[pred.name] = xp.reshape(arr, (math.prod(batch_shape),) + tuple(
                arr.shape[len(batch_shape):]))
    return batch_shape, flat


def _declared(pred, signature: Signature, arr, table: np.ndarray, xp):
    """`bool[B, dims]`: whether the context atom of each entity tuple is a declared external.

    A boolean feature's atom is true when the feature is and the grounding is declared; a
    functional one's `guess(L, guess[L])` when that value's grounding is declared.
    """
    if pred.value is None:
        return xp.logical_and(arr, xp.asarray(table[None]))
    out = xp.zeros(np.shape(arr), dtype=bool)
    for k, value in enumerate(signature.value_range(pred.value)):
        column = table[..., k]
        if column.any():
            out = xp.logical_or(out, xp.logical_and(xp.equal(arr, value),
                                                    xp.asarray(column[None])))
    return out


def _run_rule(env: E.Env, step: RuleStep, sizes):
    return E.place(env, step.frame, step.body.eval(env, step.frame), step.head,
                   sizes[step.key], "any")


# ---- describe ----------------------------------------------------------------------------


def _head_text(key: Key, head, frame: E.Frame) -> str:
    if not head:
        return key[0]
    parts = [str(h) if isinstance(h, int) else frame.names[h.axis] for h in head]
    return f"{key[0]}[{','.join(parts)}]"


def describe(rules: CompiledRules) -> str:
    """Readable text of the compiled plan (the array expression of every rule)."""
    sig = rules.signature
    lines = [f"# compiled {rules.program.file} for entities "
             + ", ".join(f"{n}={k}" for n, k in sig.entities)
             + f"; {rules.num_actions} actions"]
    lines.append("# tables: " + ", ".join(f"{key_text(k)}{list(s)}" for k, s in rules.tables))
    for step in rules.steps:
        if isinstance(step, RuleStep):
            lines.append(f"{step.loc}: {_head_text(step.key, step.head, step.frame)} |= "
                         f"{_reduce_text(step.frame, step.head, step.body)}")
        else:
            lines.extend(select.describe_choice(step, _head_text, _reduce_text))
    for step in rules.unsat:
        lines.append(f"{step.loc}: UNSAT |= {_reduce_text(step.frame, (), step.body)}")
    for key, action, offset in rules.actions:
        target = f"mask[{action}+{key[0]}]" if offset else f"mask[{action}]"
        lines.append(f"# {target} |= any({key_text(key)})")
    return "\n".join(lines)


def _reduce_text(frame: E.Frame, head, body: E.Expr, kind: str = "any") -> str:
    axes = tuple(i for i in range(frame.rank)
                 if i not in {h.axis for h in head if isinstance(h, E.Ax)})
    return E.Reduce(kind, body, axes).render(frame)

