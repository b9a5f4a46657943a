"""Inverse and forward kinematics of the 6-PUS Hexaglide (thesis Chapter 2).

Batches go through the operator-only kernels in structure-of-arrays numpy form; a single pose (shape ``(6,)``) goes
through the same kernels in Python floats (the real-time path). Both return numpy arrays.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from . import kernels as K
from .rotations import matrix_to_rpy, rotvec_to_matrix, rpy_to_matrix

if TYPE_CHECKING:  # pragma: no cover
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
    """Per-chain geometry of a batch of poses (thesis Table 2-1), array-of-structures layout."""

    R: np.ndarray      # (..., 3, 3)
    b: np.ndarray      # (..., 6, 3) b_i = R b'_i (base frame)
    lam: np.ndarray    # (..., 6)
    e: np.ndarray      # (..., 6, 3) A_i0 B_i = l_i n_i
    n: np.ndarray      # (..., 6, 3) leg unit vectors (eq. 2.16)
    disc: np.ndarray   # (..., 6) l^2 - |d|^2 + (d.u)^2; < 0 means the leg cannot reach


def is_single(pose: np.ndarray) -> bool:
    return pose.shape == (6,)


# ----------------------------------------------------------------------------- batch (SoA numpy) path

def soa_pose(pose: np.ndarray) -> tuple[tuple, tuple]:
    """(R entries, p) of a batch of poses, each component of shape (..., 1) to broadcast over the chains."""
    R = K.rotation(np.sin, np.cos, pose[..., 3:4], pose[..., 4:5], pose[..., 5:6])
    return R, (pose[..., 0:1], pose[..., 1:2], pose[..., 2:3])


def soa_vec(x: np.ndarray) -> tuple:
    """Six-vector batch (..., 6) -> tuple of six (..., 1) components."""
    return tuple(x[..., k:k + 1] for k in range(6))


def soa_ik(model: "RobotModel", pose: np.ndarray) -> tuple:
    """(R, lam, e, b, disc) in SoA form for a batch of poses."""
    R, p = soa_pose(pose)
    with np.errstate(invalid="ignore"):
        lam, e, b, disc = K.chain_ik(R, p, model.chain_const, np.sqrt)
    return R, lam, e, b, disc


def chain_state(model: "RobotModel", pose: np.ndarray) -> ChainState:
    """Eq. 2.4 d_i = p + R b'_i - a_i, eq. 2.8 (any rail direction u_i), eq. 2.16 n_i, for a batch."""
    pose = np.asarray(pose, dtype=float)
    R, lam, e, b, disc = soa_ik(model, pose)
    Rm = np.stack(R, axis=-1)[..., 0, :].reshape(pose.shape[:-1] + (3, 3))
    e_a = np.stack(e, axis=-1)
    return ChainState(Rm, np.stack(b, axis=-1), lam, e_a, e_a / model.leg_length[:, None], disc)


def jacobian_inv_from_state(model: "RobotModel", cs: ChainState) -> np.ndarray:
    """J^-1 rows [n_i^T, (b_i x n_i)^T] / (n_i . u_i) (eq. 2.14-2.17) from an AoS chain state."""
    e = tuple(cs.e[..., k] for k in range(3))
    b = tuple(cs.b[..., k] for k in range(3))
    return np.stack(K.jinv_row(e, b, model.chain_const), axis=-1)


# ----------------------------------------------------------------------------- scalar (Python float) path

def scalar_pose(pose) -> tuple[tuple, tuple]:
    x, y, z, roll, pitch, yaw = pose.tolist() if isinstance(pose, np.ndarray) else (float(v) for v in pose)
    return K.rotation(math.sin, math.cos, roll, pitch, yaw), (x, y, z)


def scalar_ik(model: "RobotModel", R: tuple, p: tuple) -> list:
    sq = K.safe_sqrt
    return [K.chain_ik(R, p, c, sq) for c in model.chain_const_scalar]


# ----------------------------------------------------------------------------- public algorithms

def ik(model: "RobotModel", pose: np.ndarray) -> np.ndarray:
    """Slider positions (eq. 2.8); NaN where the leg cannot reach the pose."""
    pose = np.asarray(pose, dtype=float)
    if is_single(pose):
        R, p = scalar_pose(pose)
        return np.array([ch[0] for ch in scalar_ik(model, R, p)])
    return soa_ik(model, pose)[1]


def jacobian_inv(model: "RobotModel", pose: np.ndarray) -> np.ndarray:
    """J^-1 (..., 6, 6): lamd = J^-1 S-dot (eq. 2.17-2.18)."""
    pose = np.asarray(pose, dtype=float)
    if is_single(pose):
        R, p = scalar_pose(pose)
        return np.array([K.jinv_row(ch[1], ch[2], c)
                         for ch, c in zip(scalar_ik(model, R, p), model.chain_const_scalar)])
    _, _, e, b, _ = soa_ik(model, pose)
    return np.stack(K.jinv_row(e, b, model.chain_const), axis=-1)


def slider_rates(model: "RobotModel", pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> tuple:
    """(lam, lamd, lamdd) of a pose, twist and acceleration (eq. 2.8, 2.18, 2.19)."""
    pose = np.asarray(pose, dtype=float)
    twist = np.asarray(twist, dtype=float)
    accel = np.asarray(accel, dtype=float)
    if is_single(pose) and twist.shape == (6,) and accel.shape == (6,):
        R, p = scalar_pose(pose)
        tw, ac = tuple(twist.tolist()), tuple(accel.tolist())
        out = []
        for (lam, e, b, _), c in zip(scalar_ik(model, R, p), model.chain_const_scalar):
            lamd, lamdd, _, _ = K.chain_rates(e, b, c, tw, ac)
            out.append((lam, lamd, lamdd))
        return tuple(np.array(col) for col in zip(*out))
    shape = np.broadcast_shapes(pose.shape, twist.shape, accel.shape)
    pose, twist, accel = (np.broadcast_to(x, shape) for x in (pose, twist, accel))
    _, lam, e, b, _ = soa_ik(model, pose)
    lamd, lamdd, _, _ = K.chain_rates(e, b, model.chain_const, soa_vec(twist), soa_vec(accel))
    return lam, lamd, lamdd


MAX_STEP = 0.1      # largest Newton step [m or rad] per iteration; keeps cold solves out of unreachable regions


def _clamp_step(dS: np.ndarray) -> np.ndarray:
    big = np.max(np.abs(dS), axis=-1, keepdims=True)
    return dS * np.minimum(1.0, MAX_STEP / np.maximum(big, 1e-300))


def slider_velocity(model: "RobotModel", pose: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """lamd = J^-1 S-dot (eq. 2.18)."""
    pose = np.asarray(pose, dtype=float)
    twist = np.asarray(twist, dtype=float)
    if is_single(pose) and twist.shape == (6,):
        R, p = scalar_pose(pose)
        tw = tuple(twist.tolist())
        return np.array([K.chain_velocity(ch[1], ch[2], c, tw)
                         for ch, c in zip(scalar_ik(model, R, p), model.chain_const_scalar)])
    shape = np.broadcast_shapes(pose.shape, twist.shape)
    _, _, e, b, _ = soa_ik(model, np.broadcast_to(pose, shape))
    return K.chain_velocity(e, b, model.chain_const, soa_vec(np.broadcast_to(twist, shape)))


def fk_solve(model: "RobotModel", lam: np.ndarray, guess: np.ndarray | None = None, *, tol: float = 1e-12,
             max_iter: int = 30) -> FKResult:
    """Newton-Raphson on r(X) = ik(X) - lam with the Jacobian (the thesis notes FK is needed for control, 3.2).

    The step dS = -J r is taken in twist space and applied to the orientation as R <- exp([dw]x) R, so it is well
    defined near any Euler-angle configuration; steps are clamped to MAX_STEP and halved while they would leave the
    reachable set. Quadratic convergence near the guess (default: home). Entries that do not reach ``tol`` within
    ``max_iter``, or start outside the reachable set, are flagged ``converged = False``.
    """
    lam = np.asarray(lam, dtype=float)
    if lam.shape == (6,) and (guess is None or np.shape(guess) == (6,)):
        return _fk_scalar(model, lam, model.home_pose if guess is None else np.asarray(guess, float), tol, max_iter)
    batch = lam.shape[:-1]
    start = model.home_pose if guess is None else np.asarray(guess, dtype=float)
    pose = np.broadcast_to(start, batch + (6,)).copy()
    R = rpy_to_matrix(pose[..., 3:6])
    p = pose[..., 0:3].copy()

    def evaluate(p, R):
        cs = chain_state(model, np.concatenate([p, matrix_to_rpy(R)], axis=-1))
        r = cs.lam - lam
        return cs, r, np.max(np.abs(r), axis=-1)

    cs, r, residual = evaluate(p, R)
    it = 0
    for it in range(1, max_iter + 1):
        active = np.isfinite(residual) & (residual > tol)
        if not np.any(active):
            break
        Jinv = jacobian_inv_from_state(model, cs)
        r_safe = np.where(active[..., None], r, 0.0)
        Jinv = np.where(active[..., None, None], Jinv, np.eye(6))
        try:
            dS = np.linalg.solve(Jinv, -r_safe[..., None])[..., 0]
        except np.linalg.LinAlgError:   # a singular entry in the batch: least squares for all of them
            dS = -np.einsum("...ij,...j->...i", np.linalg.pinv(np.nan_to_num(Jinv)), r_safe)
        dS = _clamp_step(dS)
        for _ in range(12):            # backtrack where the step would leave the reachable set
            p_try = p + dS[..., 0:3]
            R_try = np.einsum("...ij,...jk->...ik", rotvec_to_matrix(dS[..., 3:6]), R)
            cs_try, r_try, res_try = evaluate(p_try, R_try)
            lost = active & ~np.isfinite(res_try)
            if not np.any(lost):
                break
            dS = np.where(lost[..., None], 0.5 * dS, dS)
        keep = active & np.isfinite(res_try)
        p = np.where(keep[..., None], p_try, p)
        R = np.where(keep[..., None, None], R_try, R)
        cs, r, residual = evaluate(p, R)
    pose = np.concatenate([p, matrix_to_rpy(R)], axis=-1)
    return FKResult(pose=pose, converged=np.isfinite(residual) & (residual <= tol), iterations=it,
                    residual=residual)


def _fk_scalar(model: "RobotModel", lam: np.ndarray, guess: np.ndarray, tol: float, max_iter: int) -> FKResult:
    target = lam.tolist()
    R, p = scalar_pose(guess)
    chains = scalar_ik(model, R, p)
    r = [ch[0] - t for ch, t in zip(chains, target)]
    res = max(abs(v) for v in r)
    it = 0
    for it in range(1, max_iter + 1):
        if not math.isfinite(res) or res <= tol:
            break
        rows = [K.jinv_row(ch[1], ch[2], c) for ch, c in zip(chains, model.chain_const_scalar)]
        try:
            dS = K.solve6(rows, [-v for v in r])
        except ZeroDivisionError:
            res = math.nan
            break
        big = max(abs(v) for v in dS)
        if big > MAX_STEP:
            dS = [v * (MAX_STEP / big) for v in dS]
        for _ in range(12):
            p_try = (p[0] + dS[0], p[1] + dS[1], p[2] + dS[2])
            R_try = K.rotvec_rotation(R, dS[3], dS[4], dS[5])
            chains_try = scalar_ik(model, R_try, p_try)
            r_try = [ch[0] - t for ch, t in zip(chains_try, target)]
            res_try = max(abs(v) for v in r_try)
            if math.isfinite(res_try):
                break
            dS = [0.5 * v for v in dS]
        if not math.isfinite(res_try):
            break
        p, R, chains, r, res = p_try, R_try, chains_try, r_try, res_try
    ok = math.isfinite(res) and res <= tol
    return FKResult(pose=np.array(p + K.rpy_of(R)), converged=np.array(ok), iterations=it,
                    residual=np.array(res if math.isfinite(res) else math.inf))
