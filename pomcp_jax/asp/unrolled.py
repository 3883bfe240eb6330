"""An array module whose arrays hold one JAX scalar per element: the compiled rules unrolled.

`CompiledRules.evaluate` is written against an array module `xp` (numpy or jax.numpy). This
module is a third one: its arrays are numpy object arrays whose elements are JAX scalars or
Python constants, so every reduction over an entity axis becomes a chain of scalar
operations and constants fold away while tracing. Why: on CPU, XLA ends a fusion at every
reduction, and each fusion is a kernel launch of its own. Inside the search loop, the
paper's RockSample rules written with jax.numpy add 31 kernels to every simulation and
cost 1.28x plain POMCP when the loops run kernel by kernel; this way (with
`tree._packed`'s packed mask and RockSample's reduction-free features) they fuse into the
node's row writes: 1.07-1.14x kernel by kernel, 1.03-1.04x with the search loop compiled
to one function (docs/performance.md). Only for one
context at a time (a batch of B contexts would unroll B times); `CompiledRules.mask`
chooses.
"""

from __future__ import annotations

import functools
import operator

import jax
import jax.numpy as jnp
import numpy as np

int32 = np.int32
bool_ = np.bool_


def _plain(x):
    """A numpy scalar as the Python value (so that it folds with other constants)."""
    return x.item() if isinstance(x, np.generic) else x


def _constant(x) -> bool:
    return isinstance(x, (bool, int))


def _elementwise(op, nargs: int):
    """`op` over the elements of object arrays (numpy scalars passed as Python values)."""
    ufunc = np.frompyfunc(lambda *args: op(*(_plain(a) for a in args)), nargs, 1)
    return lambda *args: _wrap(ufunc(*args))


def _lift(py_op, jax_op, nargs: int):
    """An elementwise op over object arrays: Python's on constants, JAX's otherwise."""
    def one(*args):
        return py_op(*args) if all(_constant(a) for a in args) else jax_op(*args)
    return _elementwise(one, nargs)


def _wrap(x):
    """Always an object array (ufuncs return a bare element for 0-d inputs)."""
    if isinstance(x, np.ndarray) and x.dtype == object:
        return x
    out = np.empty(np.shape(x), object)
    out[...] = _plain(x) if np.ndim(x) == 0 else x
    return out


def _logical(absorbing: bool, jax_op):
    """`and` (absorbing False) or `or` (absorbing True), folding a constant operand away."""
    def op(a, b):
        for x, y in ((a, b), (b, a)):
            if _constant(x):
                return absorbing if x == absorbing else y
        return jax_op(a, b)
    return op


def _select(c, a, b):
    if _constant(c):
        return a if c else b
    return jnp.where(c, a, b)


def _sign(x):
    return (x > 0) - (x < 0)


def _to_int(x):
    return int(x) if _constant(x) else jnp.asarray(x, jnp.int32)


add = _lift(operator.add, jnp.add, 2)
subtract = _lift(operator.sub, jnp.subtract, 2)
multiply = _lift(operator.mul, jnp.multiply, 2)
negative = _lift(operator.neg, jnp.negative, 1)
less = _lift(operator.lt, jnp.less, 2)
less_equal = _lift(operator.le, jnp.less_equal, 2)
greater = _lift(operator.gt, jnp.greater, 2)
greater_equal = _lift(operator.ge, jnp.greater_equal, 2)
equal = _lift(operator.eq, jnp.equal, 2)
not_equal = _lift(operator.ne, jnp.not_equal, 2)
logical_and = _elementwise(_logical(False, jnp.logical_and), 2)
logical_or = _elementwise(_logical(True, jnp.logical_or), 2)
logical_not = _lift(operator.not_, jnp.logical_not, 1)
minimum = _lift(min, jnp.minimum, 2)
maximum = _lift(max, jnp.maximum, 2)
sign = _lift(_sign, jnp.sign, 1)
where = _elementwise(_select, 3)
_as_int = _elementwise(_to_int, 1)


def clip(x, lo, hi):
    return minimum(maximum(x, lo), hi)


def asarray(x) -> np.ndarray:
    """An object array of `x`'s elements (each a static index of a JAX array, or a constant)."""
    if isinstance(x, np.ndarray) and x.dtype == object:
        return x
    if not isinstance(x, jax.Array):
        return _wrap(np.asarray(x))
    out = np.empty(x.shape, object)
    for index in np.ndindex(*x.shape):
        out[index] = x[index]
    return out


def to_jax(x: np.ndarray, dtype) -> jax.Array:
    """The JAX array of an object array's elements."""
    if not x.size:
        return jnp.zeros(x.shape, dtype)
    return jnp.stack([jnp.asarray(v, dtype) for v in x.reshape(-1)]).reshape(x.shape)


def full(shape, value, dtype=None) -> np.ndarray:
    out = np.empty(shape, object)
    out[...] = _plain(np.asarray(value, dtype).item()) if dtype is not None else value
    return out


def zeros(shape, dtype=None) -> np.ndarray:
    return full(shape, False if dtype in (bool, np.bool_) else 0)


def ones(shape, dtype=None) -> np.ndarray:
    return full(shape, True if dtype in (bool, np.bool_) else 1)


def zeros_like(x) -> np.ndarray:
    return zeros(np.shape(x))


def arange(n, dtype=None) -> np.ndarray:
    # real integers: also used as fancy indices
    return np.arange(n, dtype=dtype)


def _reduce(fn, identity, arr, axis, keepdims: bool) -> np.ndarray:
    """`fn` folded over `axis` (int, tuple or None) as a chain of elementwise ops."""
    arr = _wrap(arr)
    axes = range(arr.ndim) if axis is None else (axis,) if isinstance(axis, int) else axis
    for a in sorted((a % arr.ndim for a in axes), reverse=True):
        parts = [np.take(arr, i, axis=a) for i in range(arr.shape[a])]
        arr = functools.reduce(fn, parts, full(arr.shape[:a] + arr.shape[a + 1:], identity))
        if keepdims:
            arr = np.expand_dims(arr, a)
    return arr


def any(arr, axis=None, keepdims: bool = False) -> np.ndarray:
    return _reduce(logical_or, False, arr, axis, keepdims)


def sum(arr, axis=None, keepdims: bool = False, dtype=None) -> np.ndarray:
    return _reduce(add, 0, _as_int(arr), axis, keepdims)


def _array(x) -> np.ndarray:
    """`x` as a numpy array, keeping integer arrays (indices) as they are."""
    return x if isinstance(x, np.ndarray) else _wrap(x)


def reshape(x, shape) -> np.ndarray:
    return np.reshape(_array(x), shape)


def transpose(x, axes) -> np.ndarray:
    return np.transpose(_array(x), axes)


def broadcast_to(x, shape) -> np.ndarray:
    return np.broadcast_to(_array(x), shape)


def concatenate(xs, axis: int = 0) -> np.ndarray:
    return np.concatenate([_wrap(x) for x in xs], axis=axis)


def stack(xs, axis: int = 0) -> np.ndarray:
    return np.stack([_wrap(x) for x in xs], axis=axis)
