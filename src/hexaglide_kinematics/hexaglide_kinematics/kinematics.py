"""Inverse and forward kinematics of the 6-PUS Hexaglide (thesis Chapter 2) as functions of (model, data, arrays).

Every function takes arrays with leading batch dimensions (..., 6) and broadcasts them like NumPy; a single pose
(6,) is a batch of one through the same compiled kernels (kernels/entry.py).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .batching import batch_shape, c_array, count, inputs
from .data import Data
from .kernels import dynamics as KD
from .kernels import entry as K
from .kernels.fk import MAX_STEP, fk_pose  # noqa: F401  (MAX_STEP re-exported: the FK step clamp)
from .model import RobotModel


class FKError(RuntimeError):
    """Forward kinematics did not converge; ``.result`` holds the partial :class:`FKResult`."""

    def __init__(self, msg: str, result: "FKResult"):
        super().__init__(msg)
        self.result = result


@dataclass
class FKResult:
    pose: np.ndarray          # (..., 6)
    converged: np.ndarray     # (...,) bool
    iterations: int
    residual: np.ndarray      # (...,) max |ik(pose) - lam| [m]


class ChainState(NamedTuple):
    """Per-chain geometry of a batch of poses (thesis Table 2-1)."""

    R: np.ndarray      # (..., 3, 3)
    b: np.ndarray      # (..., 6, 3) b_i = R b'_i (base frame)
    lam: np.ndarray    # (..., 6)
    e: np.ndarray      # (..., 6, 3) A_i0 B_i = l_i n_i
    n: np.ndarray      # (..., 6, 3) leg unit vectors (eq. 2.16)
    disc: np.ndarray   # (..., 6) l^2 - |d|^2 + (d.u)^2; < 0 means the leg cannot reach


# Every function has a fast path for one pose, (6,) arrays, straight into the per-pose kernels. warmup() switches
# compiling off: an unusual array (read-only, strided, another dtype) then makes numba raise TypeError and is copied
# to a C-contiguous float64 one, instead of compiling a new specialisation on the real-time path.
ONE = (6,)
F64 = np.float64


def ik(model: RobotModel, data: Data, pose: np.ndarray) -> np.ndarray:
    """Slider positions lambda (..., 6) [m] (eq. 2.4-2.8); NaN where a leg cannot reach."""
    p = np.asarray(pose, F64)
    if p.shape == ONE:
        out = np.empty(6)
        try:
            K.ik1(model.chain_table, p, data.ws, out)
        except TypeError:                    # an unusual array after warmup(): copy it, never compile
            K.ik1(model.chain_table, c_array(p), data.ws, out)
        return out
    p = c_array(p)
    shape = batch_shape(p)
    out = np.empty((count(shape), 6))
    K.ik(model.chain_table, p.reshape(-1, 6), data.ws, out)
    return out.reshape(shape)


def chain_state(model: RobotModel, data: Data, pose: np.ndarray) -> ChainState:
    """R, b, lambda, e, n and the reach discriminant of every chain (eq. 2.4, 2.8, 2.16)."""
    p = c_array(pose)
    shape = batch_shape(p)
    n = count(shape)
    R, lam, e, b, disc = np.empty((n, 9)), np.empty((n, 6)), np.empty((n, 6, 3)), np.empty((n, 6, 3)), np.empty((n, 6))
    K.chain_state(model.chain_table, p.reshape(-1, 6), data.ws, R, lam, e, b, disc)
    lead = shape[:-1]
    e = e.reshape(lead + (6, 3))
    return ChainState(R.reshape(lead + (3, 3)), b.reshape(lead + (6, 3)), lam.reshape(shape), e,
                      e / model.leg_length[:, None], disc.reshape(shape))


def jacobian_inv(model: RobotModel, data: Data, pose: np.ndarray) -> np.ndarray:
    """J^-1 = J_q^-1 J_p^-1 (..., 6, 6) (eq. 2.13-2.17): lamd = J^-1 @ twist."""
    p = c_array(pose)
    shape = batch_shape(p)
    out = np.empty((count(shape), 6, 6))
    K.jacobian_inv(model.chain_table, p.reshape(-1, 6), data.ws, out)
    return out.reshape(shape + (6,))


def slider_velocity(model: RobotModel, data: Data, pose: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """lamd = J^-1 S-dot (eq. 2.18)."""
    p, t = np.asarray(pose, F64), np.asarray(twist, F64)
    if p.shape == ONE and t.shape == ONE:
        out = np.empty(6)
        try:
            K.slider_velocity1(model.chain_table, p, t, data.ws, out)
        except TypeError:
            K.slider_velocity1(model.chain_table, c_array(p), c_array(t), data.ws, out)
        return out
    shape, (p, t) = inputs(p, t)
    out = np.empty((count(shape), 6))
    K.slider_velocity(model.chain_table, p, t, data.ws, out)
    return out.reshape(shape)


def slider_acceleration(model: RobotModel, data: Data, pose: np.ndarray, twist: np.ndarray,
                        accel: np.ndarray) -> np.ndarray:
    """lamdd = J^-1 S-dd + d(J^-1)/dt S-d (eq. 2.19)."""
    p, t, a = np.asarray(pose, F64), np.asarray(twist, F64), np.asarray(accel, F64)
    if p.shape == ONE and t.shape == ONE and a.shape == ONE:
        out = np.empty(6)
        try:
            K.slider_acceleration1(model.chain_table, p, t, a, data.ws, out)
        except TypeError:
            K.slider_acceleration1(model.chain_table, c_array(p), c_array(t), c_array(a), data.ws, out)
        return out
    shape, (p, t, a) = inputs(p, t, a)
    out = np.empty((count(shape), 6))
    K.slider_acceleration(model.chain_table, p, t, a, data.ws, out)
    return out.reshape(shape)


def slider_state(model: RobotModel, data: Data, pose: np.ndarray, twist: np.ndarray,
                 accel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lambda, lambda-dot, lambda-ddot) in one pass (eq. 2.8, 2.18, 2.19)."""
    shape, (p, t, a) = inputs(pose, twist, accel)
    out = np.empty((count(shape), 3, 6))
    K.slider_state(model.chain_table, p, t, a, data.ws, out)
    return out[:, 0].reshape(shape), out[:, 1].reshape(shape), out[:, 2].reshape(shape)


def twist_from_sliders(model: RobotModel, data: Data, pose: np.ndarray, lamd: np.ndarray) -> np.ndarray:
    """Platform twist S-d = J lamd (eq. 2.18 solved for S-d)."""
    p, v = np.asarray(pose, F64), np.asarray(lamd, F64)
    if p.shape == ONE and v.shape == ONE:
        out = np.empty(6)
        try:
            KD.twist_from_sliders(model.chain_table, p, v, data.ws, out)
        except TypeError:
            KD.twist_from_sliders(model.chain_table, c_array(p), c_array(v), data.ws, out)
        return out
    shape, (p, v) = inputs(p, v)
    out = np.empty((count(shape), 6))
    K.twist_from_sliders(model.chain_table, p, v, data.ws, out)
    return out.reshape(shape)


def accel_from_sliders(model: RobotModel, data: Data, pose: np.ndarray, twist: np.ndarray,
                       lamdd: np.ndarray) -> np.ndarray:
    """Platform acceleration S-dd = J (lamdd - d(J^-1)/dt S-d) (eq. 2.19 solved for S-dd)."""
    p, t, a = np.asarray(pose, F64), np.asarray(twist, F64), np.asarray(lamdd, F64)
    if p.shape == ONE and t.shape == ONE and a.shape == ONE:
        out = np.empty(6)
        try:
            KD.accel_from_sliders(model.chain_table, p, t, a, data.ws, out)
        except TypeError:
            KD.accel_from_sliders(model.chain_table, c_array(p), c_array(t), c_array(a), data.ws, out)
        return out
    shape, (p, t, a) = inputs(p, t, a)
    out = np.empty((count(shape), 6))
    K.accel_from_sliders(model.chain_table, p, t, a, data.ws, out)
    return out.reshape(shape)


def fk_solve(model: RobotModel, data: Data, lam: np.ndarray, guess: np.ndarray | None = None, *,
             tol: float = 1e-12, max_iter: int = 30) -> FKResult:
    """Forward kinematics by Newton-Raphson on the IK residual (kernels/fk.py), warm start ``guess`` (default home).

    Entries that do not reach ``tol`` within ``max_iter``, or start outside the reachable set, have
    ``converged = False``; ``iterations`` is the largest count of the batch.
    """
    q = np.asarray(lam, F64)
    g = model.home_pose if guess is None else np.asarray(guess, F64)
    if q.shape == ONE and g.shape == ONE:
        pose = np.empty(6)
        try:
            it, res = fk_pose(model.chain_table, q, g, float(tol), int(max_iter), data.ws, pose)
        except TypeError:
            it, res = fk_pose(model.chain_table, c_array(q), c_array(g), float(tol), int(max_iter), data.ws, pose)
        return FKResult(pose=pose, converged=np.array(res <= tol), iterations=it, residual=np.array(res))
    shape, (q, g) = inputs(q, g)
    n = count(shape)
    pose, conv, res = np.empty((n, 6)), np.empty(n, dtype=np.bool_), np.empty(n)
    it = K.fk(model.chain_table, q, g, float(tol), int(max_iter), data.ws, pose, conv, res)
    lead = shape[:-1]
    return FKResult(pose=pose.reshape(shape), converged=conv.reshape(lead), iterations=int(it),
                    residual=res.reshape(lead))


def fk(model: RobotModel, data: Data, lam: np.ndarray, guess: np.ndarray | None = None, *, tol: float = 1e-12,
       max_iter: int = 30) -> np.ndarray:
    """Pose from slider positions; raises :class:`FKError` where Newton does not converge."""
    res = fk_solve(model, data, lam, guess, tol=tol, max_iter=max_iter)
    if not np.all(res.converged):
        bad = int(np.size(res.converged) - np.count_nonzero(res.converged))
        raise FKError(f"forward kinematics did not converge for {bad} of {np.size(res.converged)} "
                      f"slider vectors (max residual {np.nanmax(res.residual):.3e} m)", res)
    return res.pose
