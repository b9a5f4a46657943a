"""Quintic Hermite segments (no ROS): the one polynomial the controller samples the slider IK with and the sea model
uses for its published trajectories and its continuity blend.

A segment of length ``h`` in the normalised time ``s = (t - t0) / h`` is ``p(s) = c0 + c1 s + ... + c5 s^5`` with
position, rate and acceleration matched at both ends (C2 between segments). Coefficients carry the scaling by
``h``: ``c1 = h v0``, ``c2 = h^2 a0 / 2``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["coefficients", "evaluate"]


def coefficients(p0: np.ndarray, v0: np.ndarray, a0: np.ndarray, p1: np.ndarray, v1: np.ndarray, a1: np.ndarray,
                 h) -> np.ndarray:
    """Coefficients (..., 6, n) of the quintic from (p0, v0, a0) to (p1, v1, a1) (each (..., n)) over ``h``
    (scalar or (..., 1))."""
    h = np.asarray(h, dtype=float)
    v0, v1 = v0 * h, v1 * h
    a0, a1 = a0 * (h * h), a1 * (h * h)
    dp = p1 - p0
    c3 = 10 * dp - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
    c4 = -15 * dp + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
    c5 = 6 * dp - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
    return np.stack(np.broadcast_arrays(p0, v0, 0.5 * a0, c3, c4, c5), axis=-2)


def evaluate(coef: np.ndarray, s, h) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, rate and acceleration (..., n) of the segments ``coef`` (..., 6, n) at normalised times ``s``
    (scalar or (..., 1)), ``h`` as in :func:`coefficients`."""
    if coef.ndim == 2 and not isinstance(s, np.ndarray) and not isinstance(h, np.ndarray):
        # one sample of one segment (the controller, every cycle): a (3, 6) basis times the coefficients, 5x faster
        # than the elementwise form below on this size
        x, hi = float(s), 1.0 / float(h)
        x2, x3 = x * x, x * x * x
        basis = np.array([[1.0, x, x2, x3, x2 * x2, x2 * x3],
                          [0.0, hi, 2 * x * hi, 3 * x2 * hi, 4 * x3 * hi, 5 * x2 * x2 * hi],
                          [0.0, 0.0, 2 * hi * hi, 6 * x * hi * hi, 12 * x2 * hi * hi, 20 * x3 * hi * hi]])
        q = basis @ coef
        return q[0], q[1], q[2]
    s = np.asarray(s, dtype=float)
    h = np.asarray(h, dtype=float)
    c0, c1, c2, c3, c4, c5 = (coef[..., j, :] for j in range(6))
    pos = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))))
    vel = (c1 + s * (2 * c2 + s * (3 * c3 + s * (4 * c4 + s * 5 * c5)))) / h
    acc = (2 * c2 + s * (6 * c3 + s * (12 * c4 + s * 20 * c5))) / (h * h)
    return pos, vel, acc
