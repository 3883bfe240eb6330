"""Array expressions: what one rule body becomes, evaluated with numpy or jax.numpy.

A rule body is a conjunction over the axes of its entity variables (`R` -> an axis of size M).
Every expression evaluates to an array of shape `[B, s_0, ..., s_{m-1}]` where B is the
(flattened) batch and `s_i` is either the size of axis i or 1 (broadcast), so that `&`, `|` and
comparisons are plain broadcasting and `any`/`sum` over a variable is a reduction with
keepdims. Gathers with distinct variables are transposes/reshapes, not one-hot tensors, so the
compiled mask stays a handful of fused elementwise ops under `jit`.

The same tree renders itself as text (`describe()`), which is why the compiler builds it rather
than closures: what is printed is what runs.
"""

from __future__ import annotations

import dataclasses
from typing import Any


@dataclasses.dataclass(frozen=True)
class Frame:
    """The axes of one rule: variable names and sizes, in axis order."""

    names: tuple[str, ...]
    sizes: tuple[int, ...]

    @property
    def rank(self) -> int:
        return len(self.names)


@dataclasses.dataclass
class Env:
    """What an evaluation reads: the array module, features and derived tables `[B, ...]`."""

    xp: Any
    features: dict[str, Any]
    tables: dict[tuple[str, int], Any]
    batch: int


class Expr:
    def eval(self, env: Env, frame: Frame):  # -> array [B|1, s_0..s_{m-1}]
        raise NotImplementedError

    def render(self, frame: Frame) -> str:
        raise NotImplementedError


def _expand(xp, arr, frame: Frame, axes: tuple[int, ...]):
    """`arr` `[B, n_axes[0], ...]` (dims in the order of `axes`, all distinct) -> frame layout."""
    order = sorted(range(len(axes)), key=lambda j: axes[j])
    if order != list(range(len(axes))):
        arr = xp.transpose(arr, (0,) + tuple(1 + j for j in order))
    present = set(axes)
    shape = (arr.shape[0],) + tuple(frame.sizes[i] if i in present else 1
                                    for i in range(frame.rank))
    return xp.reshape(arr, shape)


def _iota(xp, frame: Frame, axis: int):
    shape = [1] * (frame.rank + 1)
    shape[axis + 1] = frame.sizes[axis]
    return xp.reshape(xp.arange(frame.sizes[axis], dtype=xp.int32), shape)


@dataclasses.dataclass(frozen=True)
class Gather(Expr):
    """`source[name][index]`: a feature array (values or booleans) or a derived table.

    `index[j]` is an int (a constant entity) or `Ax(i)` (the frame's axis i).
    """

    name: str
    index: tuple[Any, ...]
    table: tuple[str, int] | None = None  # the derived predicate key, or None for a feature

    def eval(self, env, frame):
        xp = env.xp
        arr = env.tables[self.table] if self.table else env.features[self.name]
        consts = tuple(i if isinstance(i, int) else slice(None) for i in self.index)
        if any(isinstance(i, int) for i in self.index):
            arr = arr[(slice(None),) + consts]
        axes = tuple(i.axis for i in self.index if isinstance(i, Ax))
        if len(set(axes)) == len(axes):
            return _expand(xp, arr, frame, axes)
        batch = xp.reshape(xp.arange(arr.shape[0]), (arr.shape[0],) + (1,) * frame.rank)
        return arr[(batch,) + tuple(_iota(xp, frame, a) for a in axes)]

    def render(self, frame):
        parts = [str(i) if isinstance(i, int) else frame.names[i.axis] for i in self.index]
        return f"{self.name}[{','.join(parts)}]" if parts else self.name


@dataclasses.dataclass(frozen=True)
class Ax:
    axis: int


@dataclasses.dataclass(frozen=True)
class Iota(Expr):
    """The entity index held by axis `axis` (an entity variable used as a number)."""

    axis: int

    def eval(self, env, frame):
        return _iota(env.xp, frame, self.axis)

    def render(self, frame):
        return frame.names[self.axis]


@dataclasses.dataclass(frozen=True)
class Const(Expr):
    value: int | bool

    def eval(self, env, frame):
        dtype = env.xp.bool_ if isinstance(self.value, bool) else env.xp.int32
        return env.xp.full((1,) * (frame.rank + 1), self.value, dtype=dtype)

    def render(self, frame):
        return str(self.value).lower() if isinstance(self.value, bool) else str(self.value)


# named functions rather than operators: the unrolled module's object arrays cannot compare
_BINARY = {"+": "add", "-": "subtract", "*": "multiply", "<": "less", "<=": "less_equal",
           ">": "greater", ">=": "greater_equal", "=": "equal", "!=": "not_equal"}


@dataclasses.dataclass(frozen=True)
class Binary(Expr):
    """Integer arithmetic (+ - *) or a comparison (< <= > >= = !=)."""

    op: str
    left: Expr
    right: Expr

    def eval(self, env, frame):
        fn = getattr(env.xp, _BINARY[self.op])
        return fn(self.left.eval(env, frame), self.right.eval(env, frame))

    def render(self, frame):
        op = "==" if self.op == "=" else self.op
        return f"({self.left.render(frame)} {op} {self.right.render(frame)})"


@dataclasses.dataclass(frozen=True)
class Negate(Expr):
    arg: Expr

    def eval(self, env, frame):
        return env.xp.negative(self.arg.eval(env, frame))

    def render(self, frame):
        return f"-{self.arg.render(frame)}"


@dataclasses.dataclass(frozen=True)
class Not(Expr):
    arg: Expr

    def eval(self, env, frame):
        return env.xp.logical_not(self.arg.eval(env, frame))

    def render(self, frame):
        return f"~{self.arg.render(frame)}"


@dataclasses.dataclass(frozen=True)
class And(Expr):
    items: tuple[Expr, ...]

    def eval(self, env, frame):
        out = self.items[0].eval(env, frame) if self.items else Const(True).eval(env, frame)
        for item in self.items[1:]:
            out = env.xp.logical_and(out, item.eval(env, frame))
        return out

    def render(self, frame):
        return " & ".join(i.render(frame) for i in self.items) if self.items else "true"


@dataclasses.dataclass(frozen=True)
class Or(Expr):
    items: tuple[Expr, ...]

    def eval(self, env, frame):
        out = self.items[0].eval(env, frame) if self.items else Const(False).eval(env, frame)
        for item in self.items[1:]:
            out = env.xp.logical_or(out, item.eval(env, frame))
        return out

    def render(self, frame):
        if not self.items:
            return "false"
        return "(" + " | ".join(i.render(frame) for i in self.items) + ")"


@dataclasses.dataclass(frozen=True)
class Reduce(Expr):
    """`any` (bool) or `sum` (int) over some axes of the frame, keeping them as size 1."""

    kind: str  # "any" | "sum"
    arg: Expr
    axes: tuple[int, ...]

    def eval(self, env, frame):
        arr = self.arg.eval(env, frame)
        if not self.axes:
            return arr
        dims = tuple(1 + a for a in self.axes)
        if self.kind == "any":
            return env.xp.any(arr, axis=dims, keepdims=True)
        return env.xp.sum(arr, axis=dims, keepdims=True, dtype=env.xp.int32)

    def render(self, frame):
        if not self.axes:
            return self.arg.render(frame)
        names = ",".join(frame.names[a] for a in self.axes)
        return f"{self.kind}_{{{names}}}({self.arg.render(frame)})"


@dataclasses.dataclass(frozen=True)
class Where(Expr):
    """`cond ? value : 0` -- a weight where a weak constraint's body holds."""

    cond: Expr
    value: Expr

    def eval(self, env, frame):
        return env.xp.where(self.cond.eval(env, frame), self.value.eval(env, frame), 0)

    def render(self, frame):
        return f"where({self.cond.render(frame)}, {self.value.render(frame)}, 0)"


def place(env: Env, frame: Frame, arr, head: tuple[Any, ...], sizes: tuple[int, ...],
          kind: str):
    """A body array `[B|1, frame]` -> the head's table `[B, sizes...]`.

    `head[j]` is `Ax(i)` or an int constant; axes not in the head are reduced with `kind`
    ("any" for rules, "sum" for weights). Distinct head variables are a transpose; constants
    and repeated variables go through an equality with the head's own index (rare, small).
    """
    xp = env.xp
    head_axes = [h.axis for h in head if isinstance(h, Ax)]
    rest = tuple(i for i in range(frame.rank) if i not in head_axes)
    if rest:
        dims = tuple(1 + a for a in rest)
        arr = (xp.any(arr, axis=dims, keepdims=True) if kind == "any"
               else xp.sum(arr, axis=dims, keepdims=True, dtype=xp.int32))
    arr = xp.broadcast_to(arr, (env.batch,) + tuple(
        frame.sizes[i] if i in head_axes else 1 for i in range(frame.rank)))
    if all(isinstance(h, Ax) for h in head) and len(set(head_axes)) == len(head_axes):
        arr = xp.reshape(arr, (env.batch,) + tuple(frame.sizes[a] for a in sorted(head_axes)))
        order = sorted(head_axes)
        perm = (0,) + tuple(1 + order.index(a) for a in head_axes)
        return xp.transpose(arr, perm) if perm != tuple(range(len(perm))) else arr
    # general: out[b, k_0..k_{h-1}] = reduce over frame of arr & AND_j (k_j == head_j)
    h = len(head)
    arr = xp.reshape(arr, arr.shape + (1,) * h)
    match = None
    for j, entry in enumerate(head):
        shape = [1] * (1 + frame.rank + h)
        shape[1 + frame.rank + j] = sizes[j]
        k = xp.reshape(xp.arange(sizes[j], dtype=xp.int32), shape)
        if isinstance(entry, Ax):
            v = xp.reshape(_iota(xp, frame, entry.axis), _iota(xp, frame, entry.axis).shape
                           + (1,) * h)
        else:
            v = entry
        eq = k == v
        match = eq if match is None else xp.logical_and(match, eq)
    dims = tuple(range(1, 1 + frame.rank))
    if kind == "any":
        out = xp.logical_and(arr, match)
        out = xp.any(out, axis=dims) if dims else out
    else:
        out = xp.where(match, arr, 0)
        out = xp.sum(out, axis=dims, dtype=xp.int32) if dims else out
    return xp.broadcast_to(out, (env.batch,) + tuple(sizes))
