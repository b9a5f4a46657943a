"""Inverse and forward kinematics of the 6-PUS Hexaglide (thesis Chapter 2), vectorized over batches."""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .rotations import cross, matrix_to_rpy, rotvec_to_matrix, rpy_to_matrix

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
    """Per-chain geometry of a pose (thesis Table 2-1)."""

    R: np.ndarray      # (..., 3, 3)
    b: np.ndarray      # (..., 6, 3) b_i = R b'_i (base frame)
    lam: np.ndarray    # (..., 6)
    e: np.ndarray      # (..., 6, 3) A_i0 B_i = l_i n_i
    n: np.ndarray      # (..., 6, 3) leg unit vectors (eq. 2.16)
    disc: np.ndarray   # (..., 6) l^2 - |d|^2 + (d.u)^2; < 0 means the leg cannot reach


def chain_state(model: "RobotModel", pose: np.ndarray) -> ChainState:
    """Eq. 2.4 d_i = p + R b'_i - a_i, eq. 2.8 (generalised to any rail direction u_i), eq. 2.16 n_i."""
    pose = np.asarray(pose, dtype=float)
    R = rpy_to_matrix(pose[..., 3:6])
    b = np.einsum("...jk,ik->...ij", R, model.b_body)
    d = pose[..., None, 0:3] + b - model.a
    du = np.einsum("...ik,ik->...i", d, model.u)
    disc = model.leg_length ** 2 - np.einsum("...ik,...ik->...i", d, d) + du * du
    with np.errstate(invalid="ignore"):
        lam = du + model.branch * np.sqrt(disc)
    e = d - lam[..., None] * model.u
    n = e / model.leg_length[:, None]
    return ChainState(R, b, lam, e, n, disc)


def ik(model: "RobotModel", pose: np.ndarray) -> tuple[np.ndarray, ChainState]:
    """Slider positions (eq. 2.8); NaN where the leg cannot reach the pose."""
    cs = chain_state(model, pose)
    return cs.lam, cs


def jacobian_inv_from_state(model: "RobotModel", cs: ChainState) -> np.ndarray:
    """J^-1 rows [n_i^T, (b_i x n_i)^T] / (n_i . u_i) (eq. 2.14, 2.15, 2.17 with J_q = diag(n_i . u_i))."""
    nu = np.einsum("...ik,ik->...i", cs.n, model.u)
    rows = np.concatenate([cs.n, cross(cs.b, cs.n)], axis=-1)
    return rows / nu[..., None]


def jacobian_inv(model: "RobotModel", pose: np.ndarray) -> np.ndarray:
    return jacobian_inv_from_state(model, chain_state(model, pose))


def point_kinematics(cs: ChainState, twist: np.ndarray, accel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and acceleration of each B_i (eq. 3.16): v + w x b, a + wd x b + w x (w x b)."""
    v, w = twist[..., None, 0:3], twist[..., None, 3:6]
    acc, wd = accel[..., None, 0:3], accel[..., None, 3:6]
    wb = cross(np.broadcast_to(w, cs.b.shape), cs.b)
    vB = v + wb
    aB = acc + cross(np.broadcast_to(wd, cs.b.shape), cs.b) + cross(np.broadcast_to(w, cs.b.shape), wb)
    return vB, aB


def slider_rates(model: "RobotModel", cs: ChainState, twist: np.ndarray,
                 accel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(lamd, lamdd, e-dot, e-ddot) from the constraint |A_i0 B_i|^2 = l_i^2.

    Differentiating e.e = l^2 once gives e.(vB - lamd u) = 0, i.e. eq. 2.9c/2.18; twice gives
    lamdd = (e.aB + |e-dot|^2) / (e.u), which is eq. 2.19 (J^-1 S-dd + d(J^-1)/dt S-d) in closed form.
    """
    vB, aB = point_kinematics(cs, twist, accel)
    eu = np.einsum("...ik,ik->...i", cs.e, model.u)
    lamd = np.einsum("...ik,...ik->...i", cs.e, vB) / eu
    edot = vB - lamd[..., None] * model.u
    lamdd = (np.einsum("...ik,...ik->...i", cs.e, aB) + np.einsum("...ik,...ik->...i", edot, edot)) / eu
    eddot = aB - lamdd[..., None] * model.u
    return lamd, lamdd, edot, eddot


def ik_acceleration(model: "RobotModel", pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> np.ndarray:
    cs = chain_state(model, pose)
    twist = np.asarray(twist, dtype=float)
    accel = np.asarray(accel, dtype=float)
    return slider_rates(model, cs, twist, accel)[1]


def fk_solve(model: "RobotModel", lam: np.ndarray, guess: np.ndarray | None = None, *, tol: float = 1e-12,
             max_iter: int = 30) -> FKResult:
    """Newton-Raphson on r(X) = ik(X) - lam with the Jacobian (thesis 3.2 notes FK is needed for control).

    The step is taken in twist space (dS = -J r) and applied to the orientation as R <- exp(dw) R, so it stays
    well defined near any Euler-angle configuration. Converges quadratically near the guess. Entries that do not
    reach ``tol`` within ``max_iter`` (or leave the reachable set) are flagged ``converged = False``.
    """
    lam = np.asarray(lam, dtype=float)
    batch = lam.shape[:-1]
    if guess is None:
        pose = np.broadcast_to(model.home_pose, batch + (6,)).copy()
    else:
        pose = np.broadcast_to(np.asarray(guess, dtype=float), batch + (6,)).copy()
    R = rpy_to_matrix(pose[..., 3:6])
    p = pose[..., 0:3].copy()
    converged = np.zeros(batch, dtype=bool)
    residual = np.full(batch, np.inf)
    it = 0
    for it in range(1, max_iter + 1):
        pose_now = np.concatenate([p, matrix_to_rpy(R)], axis=-1)
        cs = chain_state(model, pose_now)
        r = cs.lam - lam
        residual = np.max(np.abs(r), axis=-1)
        ok = residual <= tol
        bad = ~np.isfinite(residual)
        converged = ok
        if np.all(ok | bad):
            break
        Jinv = jacobian_inv_from_state(model, cs)
        r_safe = np.where(np.isfinite(r), r, 0.0)
        try:
            dS = np.linalg.solve(Jinv, -r_safe[..., None])[..., 0]
        except np.linalg.LinAlgError:   # a singular entry in the batch: least squares for all of them
            dS = -np.einsum("...ij,...j->...i", np.linalg.pinv(np.nan_to_num(Jinv)), r_safe)
        dS = np.where((ok | bad)[..., None], 0.0, dS)
        p = p + dS[..., 0:3]
        R = np.einsum("...ij,...jk->...ik", rotvec_to_matrix(dS[..., 3:6]), R)
    pose = np.concatenate([p, matrix_to_rpy(R)], axis=-1)
    converged = converged & np.isfinite(residual)
    return FKResult(pose=pose, converged=converged, iterations=it, residual=residual)
