"""Forward kinematics of one slider vector by Newton-Raphson on the IK residual (the thesis notes FK is needed for
control, 3.2): the step dS = -J r is taken in twist space and applied as R <- exp([dw]x) R, so it is defined near
any Euler-angle configuration; steps are clamped to MAX_STEP and halved while they leave the reachable set."""
from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from .geometry import ik_residual, jinv_rows, rotation, rotvec_rotation, rpy_of
from .layout import W_LAM
from .linalg import solve

MAX_STEP = 0.1      # largest Newton step [m or rad]: keeps cold solves out of unreachable regions
BACKTRACK = 12      # step halvings before giving up on a step


@kernel
def fk_pose(kc: np.ndarray, lam: np.ndarray, guess: np.ndarray, tol: float, max_iter: int, ws: np.ndarray,
            pose: np.ndarray) -> tuple:
    """Pose (x, y, z, roll, pitch, yaw) of slider positions ``lam`` from the warm start ``guess`` into ``pose``.

    Returns (iterations, residual max |ik(pose) - lam|): converged when residual <= tol; NaN residual when the
    start is out of reach or the Jacobian is singular. Quadratic convergence
    near the guess; iterations counts the IK evaluations that tested convergence (1 = the guess was exact)."""
    R = rotation(guess[3], guess[4], guess[5])
    px, py, pz = guess[0], guess[1], guess[2]
    res = ik_residual(kc, R, px, py, pz, lam, ws[0])
    M = ws[1]
    it = 0
    for it in range(1, max_iter + 1):
        if not (res == res) or res <= tol:
            break
        jinv_rows(kc, ws[0], M)
        for i in range(6):
            M[i, 6] = lam[i] - ws[0, i, W_LAM]
        if not solve(M, 1):
            res = math.nan
            break
        big = 0.0
        for i in range(6):
            big = max(big, abs(M[i, 6]))
        scale = MAX_STEP / big if big > MAX_STEP else 1.0
        d0, d1, d2, d3, d4, d5 = (M[0, 6] * scale, M[1, 6] * scale, M[2, 6] * scale, M[3, 6] * scale,
                                  M[4, 6] * scale, M[5, 6] * scale)
        res_try = math.nan
        for _ in range(BACKTRACK):
            R_try = rotvec_rotation(R, d3, d4, d5)
            res_try = ik_residual(kc, R_try, px + d0, py + d1, pz + d2, lam, ws[0])
            if res_try == res_try:
                break
            d0, d1, d2, d3, d4, d5 = 0.5 * d0, 0.5 * d1, 0.5 * d2, 0.5 * d3, 0.5 * d4, 0.5 * d5
        if not (res_try == res_try):      # no step stays in reach: stop where we are (not converged)
            break
        px, py, pz, R, res = px + d0, py + d1, pz + d2, R_try, res_try
    rpy = rpy_of(R)
    pose[0], pose[1], pose[2], pose[3], pose[4], pose[5] = px, py, pz, rpy[0], rpy[1], rpy[2]
    return it, res
