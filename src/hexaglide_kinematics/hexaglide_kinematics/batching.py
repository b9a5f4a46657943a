"""Shapes between the public API ((..., 6) arrays with NumPy broadcasting) and the kernels ((n, k) C arrays).

A kernel input with one row stands for every pose, so a (6,) twist with a batch of poses costs no copy.
"""
from __future__ import annotations

import math

import numpy as np

F64 = np.float64
ZERO_ROW = np.zeros((1, 6))        # the kernels' "no wrench"; an input, never written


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
