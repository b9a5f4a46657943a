"""Workspace limits of one pose: reach, stroke, passive-joint angles (thesis 4.4.1), leg clearance, conditioning.

Passive-joint angle = misalignment of the leg from its home direction, at the slider (U-joint; the slider does
not rotate, so its frame is the base frame) and at the platform (platform frame); both are 0 at home by design
(thesis 4.1). Leg clearance = distance between the axes of the 15 leg pairs; conditioning = 2-norm cond(J^-1).
"""
from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from .geometry import jinv_rows, pose_ik
from .layout import (AX, AY, AZ, HX, HY, HZ, INV_LEN, LAM_MAX, LAM_MIN, M_COND, M_DIST, M_HIGH, M_LOW, M_PJ,
                     M_REACH, M_UJ, MAX_COND, MIN_LEG_DIST, NMARGINS, PJ_MAX, UJ_MAX, UX, UY, UZ, V_COND, V_DIST,
                     V_DISC, V_LAM, V_PJ, V_UJ, W_DISC, W_EX, W_EY, W_EZ, W_LAM)
from .linalg import gram_extreme_eigenvalues


@kernel(inline=True)
def angle_between(ax: float, ay: float, az: float, bx: float, by: float, bz: float) -> float:
    """Angle between unit vectors, accurate near 0: atan2(|a x b|, a.b)."""
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + az * bz)


@kernel(inline=True)
def _clip01(x: float) -> float:
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)      # NaN stays NaN (as np.clip)


@kernel(inline=True)
def segment_distance(p1x: np.ndarray, p1y: np.ndarray, p1z: np.ndarray, q1x: np.ndarray, q1y: np.ndarray,
                     q1z: np.ndarray, p2x: np.ndarray, p2y: np.ndarray, p2z: np.ndarray, q2x: np.ndarray,
                     q2y: np.ndarray, q2z: np.ndarray) -> float:
    """Minimum distance between the segments p1-q1 and p2-q2 (Ericson, Real-Time Collision Detection 5.1.9)."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    c = d1x * rx + d1y * ry + d1z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    denom = a * e - b * b
    s = _clip01((b * f - c * e) / denom) if denom > 1e-14 * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        s = _clip01(-c / a)
    elif t > 1.0:
        s = _clip01((b - c) / a)
    t = _clip01(t)
    x = (p1x + s * d1x) - (p2x + t * d2x)
    y = (p1y + s * d1y) - (p2y + t * d2y)
    z = (p1z + s * d1z) - (p2z + t * d2z)
    return math.sqrt(x * x + y * y + z * z)


@kernel
def limit_values(kc: np.ndarray, pose: np.ndarray, ws: np.ndarray, v: np.ndarray) -> None:
    """Raw limit quantities of one pose into v (layout V_*): lambda, reach discriminant, U-joint and platform-joint
    angles [rad], the 15 leg-axis distances (pairs (0,1), (0,2) .. (4,5)) [m], cond(J^-1) (inf if singular)."""
    R = pose_ik(kc, pose, ws[0])
    for i in range(6):
        c, w = kc[i], ws[0, i]
        inv_l = c[INV_LEN]
        nx, ny, nz = w[W_EX] * inv_l, w[W_EY] * inv_l, w[W_EZ] * inv_l
        v[V_LAM + i] = w[W_LAM]
        v[V_DISC + i] = w[W_DISC]
        v[V_UJ + i] = angle_between(nx, ny, nz, c[HX], c[HY], c[HZ])
        qx = R[0] * nx + R[3] * ny + R[6] * nz                     # R^T n: the leg in the platform frame
        qy = R[1] * nx + R[4] * ny + R[7] * nz
        qz = R[2] * nx + R[5] * ny + R[8] * nz
        v[V_PJ + i] = angle_between(qx, qy, qz, c[HX], c[HY], c[HZ])
    k = V_DIST
    for i in range(6):
        ci, wi = kc[i], ws[0, i]
        ax, ay, az = ci[AX] + wi[W_LAM] * ci[UX], ci[AY] + wi[W_LAM] * ci[UY], ci[AZ] + wi[W_LAM] * ci[UZ]
        for j in range(i + 1, 6):
            cj, wj = kc[j], ws[0, j]
            bx, by, bz = cj[AX] + wj[W_LAM] * cj[UX], cj[AY] + wj[W_LAM] * cj[UY], cj[AZ] + wj[W_LAM] * cj[UZ]
            v[k] = segment_distance(ax, ay, az, ax + wi[W_EX], ay + wi[W_EY], az + wi[W_EZ],
                                    bx, by, bz, bx + wj[W_EX], by + wj[W_EY], bz + wj[W_EZ])
            k += 1
    J = ws[1]
    jinv_rows(kc, ws[0], J)
    finite = True
    for i in range(6):
        for j in range(6):
            if not math.isfinite(J[i, j]):
                finite = False
    cond = math.inf
    if finite:
        lo, hi = gram_extreme_eigenvalues(J, ws[2], ws[3, 0], ws[3, 1])
        if lo > 0.0:
            cond = math.sqrt(hi / lo)
        elif not (lo == lo):
            cond = math.nan
    v[V_COND] = cond


@kernel
def limit_margins(kc: np.ndarray, kg: np.ndarray, pose: np.ndarray, stroke_margin: float, ws: np.ndarray,
                  v: np.ndarray, m: np.ndarray) -> bool:
    """Signed margins (>= 0 inside) of every limit into m (layout M_*), the raw values into v; True when the pose
    is finite and every margin >= 0 (a NaN margin counts as a violation)."""
    limit_values(kc, pose, ws, v)
    for i in range(6):
        c = kc[i]
        m[M_REACH + i] = v[V_DISC + i]
        m[M_LOW + i] = v[V_LAM + i] - (c[LAM_MIN] + stroke_margin)
        m[M_HIGH + i] = (c[LAM_MAX] - stroke_margin) - v[V_LAM + i]
        m[M_UJ + i] = kg[UJ_MAX] - v[V_UJ + i]
        m[M_PJ + i] = kg[PJ_MAX] - v[V_PJ + i]
    for k in range(15):
        m[M_DIST + k] = v[V_DIST + k] - kg[MIN_LEG_DIST]
    m[M_COND] = kg[MAX_COND] - v[V_COND]
    ok = True
    for k in range(6):
        if not math.isfinite(pose[k]):
            ok = False
    for k in range(NMARGINS):
        if not m[k] >= 0.0:
            ok = False
    return ok
