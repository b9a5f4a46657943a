"""Shapes between the public API ((..., 6) arrays with NumPy broadcasting) and the kernels ((n, k) C arrays).

A kernel input with one row stands for every pose, so a (6,) twist with a batch of poses costs no copy.
"""
from __future__ import annotations

import math

import numpy as np

F64 = np.float64
ONE = (6,)                         # the shape of a single pose, twist, ...
ZERO_ROW = np.zeros((1, 6))        # the kernels' "no wrench"; an input, never written
ZERO6 = ZERO_ROW[0]                # ... and the per-pose kernels'


def c_array(x) -> np.ndarray:
    """x as a C-contiguous, writeable float64 array (a copy only when it is not one already)."""
    a = np.asarray(x, dtype=F64)
    flags = a.flags
    if flags.c_contiguous and flags.writeable:
        return a
    return np.array(a, dtype=F64, order="C")


def batch_shape(*arrays: np.ndarray, k: int = 6) -> tuple[int, ...]:
    """Broadcast shape of the inputs, each (..., k) (the common cases without np.broadcast_shapes, ~2 us)."""
    shape = arrays[0].shape
    for a in arrays[1:]:
        s = a.shape
        if s != shape and s != (k,):
            shape = s if shape == (k,) else np.broadcast_shapes(shape, s)
    if len(shape) == 0 or shape[-1] != k:
        raise ValueError(f"expected arrays of shape (..., {k}), got {[a.shape for a in arrays]}")
    return shape


def rows(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``a`` (C array) as (n, k) rows of a batch of ``shape``: itself, one row to broadcast, or a broadcast copy."""
    k = shape[-1]
    if a.shape == shape or (a.ndim == 1 and a.shape[0] == k):
        return a.reshape(-1, k)
    return c_array(np.broadcast_to(a, shape)).reshape(-1, k)


def count(shape: tuple[int, ...]) -> int:
    """Number of rows of a batch of ``shape`` (..., k)."""
    return math.prod(shape[:-1])


def inputs(*arrays) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Broadcast shape and (n, 6) kernel rows of the given (..., 6) arrays; None is the zero row (no wrench)."""
    given = [c_array(a) for a in arrays if a is not None]
    shape = batch_shape(*given)
    it = iter(given)
    return shape, [ZERO_ROW if a is None else rows(next(it), shape) for a in arrays]


def per_pose_or_batch(one, batch, head: tuple, arrays: tuple, tail: tuple) -> np.ndarray:
    """The (..., 6) result of a kernel pair called as ``kernel(*head, *arrays, *tail, out)``.

    Every array (6,) (None: the zero row): straight into the per-pose kernel ``one``, the real-time path. After
    warmup() compiling is off, so an unusual array (read-only, strided, another dtype) makes it raise TypeError and
    is copied to a C-contiguous float64 one instead of compiling a new specialisation. Otherwise ``batch`` over the
    broadcast (n, 6) rows (:func:`inputs`).
    """
    single = [ZERO6 if a is None else np.asarray(a, F64) for a in arrays]
    for x in single:
        if x.shape != ONE:
            return _batch(batch, head, arrays, tail)
    out = np.empty(6)
    try:
        one(*head, *single, *tail, out)
    except TypeError:                        # an unusual array after warmup(): copy it, never compile
        one(*head, *[c_array(x) for x in single], *tail, out)
    return out


def _batch(batch, head: tuple, arrays: tuple, tail: tuple) -> np.ndarray:
    shape, kernel_rows = inputs(*arrays)
    out = np.empty((count(shape), 6))
    batch(*head, *kernel_rows, *tail, out)
    return out.reshape(shape)
