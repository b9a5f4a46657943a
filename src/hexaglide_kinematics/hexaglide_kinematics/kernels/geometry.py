"""Kinematic kernels of one pose (thesis Ch. 2, App. B): rotation, IK, Jacobian rows, slider rates, Rodrigues.

``kc`` is the model's chain table, ``wc`` the chain workspace (Data.ws[0], layout.py); a pose, twist or accel
is a row of 6 floats.
Twists are (TCP velocity, omega in the base frame); R is a row-major 9-tuple.
"""
from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from .layout import (AX, AY, AZ, BPX, BPY, BPZ, BRANCH, LEN2, UX, UY, UZ, W_BX, W_BY, W_BZ, W_DISC, W_EDDX,
                     W_EDDY, W_EDDZ, W_EDX, W_EDY, W_EDZ, W_EX, W_EY, W_EZ, W_LAM, W_LAMD, W_LAMDD)


@kernel(inline=True)
def safe_sqrt(x: float) -> float:
    """sqrt that gives NaN for a negative argument (a leg that cannot reach) in both execution paths."""
    return math.sqrt(x) if x >= 0.0 else math.nan


@kernel(inline=True)
def rotation(roll: float, pitch: float, yaw: float) -> tuple:
    """Row-major R = Rz(yaw) Ry(pitch) Rx(roll) about the fixed axes (App. B)."""
    ca, sa, cb, sb = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cg, sg = math.cos(yaw), math.sin(yaw)
    return (cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa,
            sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa,
            -sb, cb * sa, cb * ca)


@kernel
def rpy_of(R: tuple) -> tuple:
    """(roll, pitch, yaw) of a row-major rotation, pitch in [-pi/2, pi/2] (inverse of :func:`rotation`)."""
    return (math.atan2(R[7], R[8]), math.atan2(-R[6], math.hypot(R[0], R[3])), math.atan2(R[3], R[0]))


@kernel
def rotvec_rotation(R: tuple, dwx: float, dwy: float, dwz: float) -> tuple:
    """exp([dw]x) R (Rodrigues), the FK update of the orientation by a small rotation vector."""
    th2 = dwx * dwx + dwy * dwy + dwz * dwz
    if th2 < 1e-16:
        a, bb = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a, bb = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    xx, yy, zz, xy, xz, yz = dwx * dwx, dwy * dwy, dwz * dwz, dwx * dwy, dwx * dwz, dwy * dwz
    e0, e1, e2 = 1.0 - bb * (yy + zz), -a * dwz + bb * xy, a * dwy + bb * xz
    e3, e4, e5 = a * dwz + bb * xy, 1.0 - bb * (xx + zz), -a * dwx + bb * yz
    e6, e7, e8 = -a * dwy + bb * xz, a * dwx + bb * yz, 1.0 - bb * (xx + yy)
    return (e0 * R[0] + e1 * R[3] + e2 * R[6], e0 * R[1] + e1 * R[4] + e2 * R[7], e0 * R[2] + e1 * R[5] + e2 * R[8],
            e3 * R[0] + e4 * R[3] + e5 * R[6], e3 * R[1] + e4 * R[4] + e5 * R[7], e3 * R[2] + e4 * R[5] + e5 * R[8],
            e6 * R[0] + e7 * R[3] + e8 * R[6], e6 * R[1] + e7 * R[4] + e8 * R[7], e6 * R[2] + e7 * R[5] + e8 * R[8])


@kernel(inline=True)
def chain_ik(c: np.ndarray, R: tuple, px: float, py: float, pz: float) -> tuple:
    """IK of one chain (c = its chain-table row): eq. 2.4 d = p + R b' - a, eq. 2.8 for any rail direction
    (lambda = d.u + h sqrt(l^2 - |d|^2 + (d.u)^2)), eq. 2.16 e = l n = d - lambda u.
    Returns (lambda, ex, ey, ez, bx, by, bz, disc); NaN lambda (disc < 0) where the leg cannot reach."""
    bx = R[0] * c[BPX] + R[1] * c[BPY] + R[2] * c[BPZ]
    by = R[3] * c[BPX] + R[4] * c[BPY] + R[5] * c[BPZ]
    bz = R[6] * c[BPX] + R[7] * c[BPY] + R[8] * c[BPZ]
    dx, dy, dz = px + bx - c[AX], py + by - c[AY], pz + bz - c[AZ]
    du = dx * c[UX] + dy * c[UY] + dz * c[UZ]
    disc = c[LEN2] - (dx * dx + dy * dy + dz * dz) + du * du
    lam = du + c[BRANCH] * safe_sqrt(disc)
    return lam, dx - lam * c[UX], dy - lam * c[UY], dz - lam * c[UZ], bx, by, bz, disc


@kernel(inline=True)
def chain_velocity(c: np.ndarray, ex: float, ey: float, ez: float, bx: float, by: float, bz: float,
                   twist: np.ndarray) -> tuple:
    """Slider velocity lamd = e.v_B / e.u (eq. 2.18, the row of J^-1 times S-dot) and e-dot = v_B - lamd u.
    Returns (lamd, edx, edy, edz, 1 / e.u)."""
    wx, wy, wz = twist[3], twist[4], twist[5]
    vBx, vBy, vBz = twist[0] + wy * bz - wz * by, twist[1] + wz * bx - wx * bz, twist[2] + wx * by - wy * bx
    inv_eu = 1.0 / (ex * c[UX] + ey * c[UY] + ez * c[UZ])
    lamd = (ex * vBx + ey * vBy + ez * vBz) * inv_eu
    return lamd, vBx - lamd * c[UX], vBy - lamd * c[UY], vBz - lamd * c[UZ], inv_eu


@kernel(inline=True)
def chain_accel(c: np.ndarray, ex: float, ey: float, ez: float, bx: float, by: float, bz: float, edx: float,
                edy: float, edz: float, inv_eu: float, twist: np.ndarray, accel: np.ndarray) -> tuple:
    """Slider acceleration from |e|^2 = l^2 differentiated twice (eq. 2.19 in closed form): lamdd =
    (e.a_B + |e-dot|^2) / e.u with a_B of B_i (eq. 3.16), which equals J^-1 S-dd + d(J^-1)/dt S-d; e-ddot =
    a_B - lamdd u. Takes e-dot and 1 / e.u of :func:`chain_velocity`. Returns (lamdd, eddx, eddy, eddz)."""
    wx, wy, wz = twist[3], twist[4], twist[5]
    dwx, dwy, dwz = accel[3], accel[4], accel[5]
    wbx, wby, wbz = wy * bz - wz * by, wz * bx - wx * bz, wx * by - wy * bx
    aBx = accel[0] + (dwy * bz - dwz * by) + (wy * wbz - wz * wby)
    aBy = accel[1] + (dwz * bx - dwx * bz) + (wz * wbx - wx * wbz)
    aBz = accel[2] + (dwx * by - dwy * bx) + (wx * wby - wy * wbx)
    lamdd = (ex * aBx + ey * aBy + ez * aBz + edx * edx + edy * edy + edz * edz) * inv_eu
    return lamdd, aBx - lamdd * c[UX], aBy - lamdd * c[UY], aBz - lamdd * c[UZ]


@kernel(inline=True)
def chain_rates(c: np.ndarray, ex: float, ey: float, ez: float, bx: float, by: float, bz: float, twist: np.ndarray,
                accel: np.ndarray) -> tuple:
    """Slider velocity and acceleration (eq. 2.18, 2.19): :func:`chain_velocity` then :func:`chain_accel`.
    Returns (lamd, lamdd, edx, edy, edz, eddx, eddy, eddz)."""
    lamd, edx, edy, edz, inv_eu = chain_velocity(c, ex, ey, ez, bx, by, bz, twist)
    lamdd, qx, qy, qz = chain_accel(c, ex, ey, ez, bx, by, bz, edx, edy, edz, inv_eu, twist, accel)
    return lamd, lamdd, edx, edy, edz, qx, qy, qz


@kernel
def chains_ik(kc: np.ndarray, R: tuple, px: float, py: float, pz: float, wc: np.ndarray) -> None:
    """:func:`chain_ik` of the six chains into the chain workspace (lambda, e, b, disc)."""
    for i in range(6):
        w = wc[i]
        w[W_LAM], w[W_EX], w[W_EY], w[W_EZ], w[W_BX], w[W_BY], w[W_BZ], w[W_DISC] = chain_ik(kc[i], R, px, py, pz)


@kernel
def pose_ik(kc: np.ndarray, pose: np.ndarray, wc: np.ndarray) -> tuple:
    """IK of one pose (x, y, z, roll, pitch, yaw) into wc; returns R."""
    R = rotation(pose[3], pose[4], pose[5])
    chains_ik(kc, R, pose[0], pose[1], pose[2], wc)
    return R


@kernel
def jinv_rows(kc: np.ndarray, wc: np.ndarray, M: np.ndarray) -> None:
    """J^-1 = J_q^-1 J_p^-1 into M[:, :6]: row i = [n_i^T, (b_i x n_i)^T] / (n_i . u_i) (eq. 2.14-2.17),
    written with e = l n (the length cancels). Needs the IK in wc."""
    for i in range(6):
        c, w = kc[i], wc[i]
        ex, ey, ez, bx, by, bz = w[W_EX], w[W_EY], w[W_EZ], w[W_BX], w[W_BY], w[W_BZ]
        k = 1.0 / (ex * c[UX] + ey * c[UY] + ez * c[UZ])
        M[i, 0], M[i, 1], M[i, 2] = ex * k, ey * k, ez * k
        M[i, 3], M[i, 4], M[i, 5] = (by * ez - bz * ey) * k, (bz * ex - bx * ez) * k, (bx * ey - by * ex) * k


@kernel
def chains_rates(kc: np.ndarray, wc: np.ndarray, twist: np.ndarray, accel: np.ndarray, second: bool) -> None:
    """:func:`chain_velocity` (or, if ``second``, :func:`chain_rates`) of the six chains into wc; needs the IK."""
    for i in range(6):
        c, w = kc[i], wc[i]
        e_b = (w[W_EX], w[W_EY], w[W_EZ], w[W_BX], w[W_BY], w[W_BZ])
        if second:
            (w[W_LAMD], w[W_LAMDD], w[W_EDX], w[W_EDY], w[W_EDZ], w[W_EDDX], w[W_EDDY],
             w[W_EDDZ]) = chain_rates(c, e_b[0], e_b[1], e_b[2], e_b[3], e_b[4], e_b[5], twist, accel)
        else:
            w[W_LAMD], w[W_EDX], w[W_EDY], w[W_EDZ], _ = chain_velocity(c, e_b[0], e_b[1], e_b[2], e_b[3], e_b[4],
                                                                        e_b[5], twist)


@kernel
def ik_residual(kc: np.ndarray, R: tuple, px: float, py: float, pz: float, target: np.ndarray, wc: np.ndarray) -> float:
    """IK at (p, R) into wc; max |lambda - target| (NaN when a leg cannot reach): the FK Newton residual."""
    chains_ik(kc, R, px, py, pz, wc)
    res = 0.0
    for i in range(6):
        r = abs(wc[i, W_LAM] - target[i])
        if r != r:                # NaN: no reach
            return math.nan
        if r > res:
            res = r
    return res
