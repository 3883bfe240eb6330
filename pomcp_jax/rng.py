"""A counter-based integer-hash PRNG for the simulation inner loops.

Why not `jax.random`: inside the millions of simulated steps of a search, threefry's key
splitting dominates the cost on CPU. Here a key is a plain `uint32[2]` array; every draw hashes
(key, element counter) with a bijective 32-bit mixer (Wellons' "lowbias32"), so a draw costs a
handful of integer ops and keys vmap, scan and shard like any other array. The streams are
deterministic: the same key gives the same numbers on every backend.

All functions are pure and traceable; `shape` arguments are static.
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp

Key = jax.Array  # uint32[2]

# Odd constants (digits of pi) separating the uses of a key, so that no derived key can
# cancel against the key it came from.
_SPLIT_TAG = 0x243F6A88
_FOLD_TAG = 0x85A308D3
_WORD_TAGS = (0x13198A2E, 0x03707344)
_SECOND_WORD = 0xA4093822


def _mix(x: jax.Array) -> jax.Array:
    """lowbias32: a bijection on uint32 with near-ideal avalanche."""
    x = x ^ (x >> 16)
    x = x * jnp.uint32(0x7FEB352D)
    x = x ^ (x >> 15)
    x = x * jnp.uint32(0x846CA68B)
    return x ^ (x >> 16)


def key(seed: int | jax.Array) -> Key:
    """A key from an integer seed. Returns `uint32[2]`."""
    return _expand(_mix(jnp.asarray(seed, jnp.uint32) ^ jnp.uint32(0x9E3779B9)))


def _expand(h: jax.Array) -> Key:
    """A key from one well-mixed word: two independent hashes of it."""
    return jnp.stack([_mix(h ^ jnp.uint32(_WORD_TAGS[0])), _mix(h ^ jnp.uint32(_WORD_TAGS[1]))])


def _stream(key: Key, tag: int) -> jax.Array:
    """The per-key hash state that every element counter is mixed with. Returns `uint32[]`."""
    return _mix(_mix(key[0] ^ jnp.uint32(tag)) + _mix(key[1] ^ jnp.uint32(_SECOND_WORD)))


def bits(key: Key, shape: Sequence[int] = ()) -> jax.Array:
    """Uniform random `uint32[shape]`."""
    size = 1
    for s in shape:
        size *= s
    counter = jnp.arange(size, dtype=jnp.uint32)
    return _mix(_stream(key, 0) ^ counter).reshape(shape)


def split(key: Key, num: int = 2) -> jax.Array:
    """`num` independent keys. Returns `uint32[num, 2]`."""
    counter = jnp.arange(2 * num, dtype=jnp.uint32)
    return _mix(_stream(key, _SPLIT_TAG) ^ counter).reshape(num, 2)


def fold_in(key: Key, data: int | jax.Array) -> Key:
    """A new key determined by `key` and the integer `data` (e.g. a step counter)."""
    data = jnp.asarray(data, jnp.uint32)
    return _expand(_mix(_stream(key, _FOLD_TAG) ^ _mix(data)))


def uniform(key: Key, shape: Sequence[int] = ()) -> jax.Array:
    """Uniform `float32[shape]` in [0, 1), 24 bits of resolution."""
    return (bits(key, shape) >> 8).astype(jnp.float32) * jnp.float32(2.0**-24)


def bernoulli(key: Key, p: jax.Array | float, shape: Sequence[int] = ()) -> jax.Array:
    """`bool[shape]`, each True with probability `p` (broadcast against `shape`)."""
    return uniform(key, shape) < p


def randint(key: Key, minval: jax.Array | int, maxval: jax.Array | int,
            shape: Sequence[int] = ()) -> jax.Array:
    """Uniform `int32[shape]` in [minval, maxval); bounds may be traced."""
    minval = jnp.asarray(minval, jnp.int32)
    span = (jnp.asarray(maxval, jnp.int32) - minval).astype(jnp.float32)
    draw = jnp.floor(uniform(key, shape) * span).astype(jnp.int32)
    return minval + jnp.minimum(draw, jnp.maximum(span.astype(jnp.int32) - 1, 0))


def choice(key: Key, mask: jax.Array) -> jax.Array:
    """A uniformly random index among the True entries of `bool[A]`.

    One draw picks the k-th True entry (cheaper inside rollouts than a draw per entry),
    found by a chain of scalar operations over the (small, static) axis rather than cumsum
    and argmax: XLA:CPU starts a new kernel at each reduction, which inside the simulation
    loops costs more than the arithmetic. Returns `int32[]`; index 0 when the mask is all
    False (callers guarantee it is not).
    """
    flags = [mask[i].astype(jnp.int32) for i in range(mask.shape[0])]
    total = sum(flags)
    # k = -1 when nothing is True, so that the count below stays 0
    k = jnp.floor(uniform(key) * total.astype(jnp.float32)).astype(jnp.int32) - (total == 0)
    index, count = 0, 0
    for flag in flags[:-1]:  # index = the number of entries whose inclusive count is <= k
        count = count + flag
        index = index + (count <= k).astype(jnp.int32)
    return jnp.asarray(index, jnp.int32)
