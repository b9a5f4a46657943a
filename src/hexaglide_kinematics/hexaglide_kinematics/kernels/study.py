"""The design study's inner loop (thesis 4.4, study_engine.py): every sample of every case through the per-pose
kernels, reduced to the per-case extrema and the sample where each occurs, without per-pose arrays.

Extrema ignore NaN samples (a case whose samples are all NaN reports NaN at sample 0) and keep the first sample
of a tie. Pose-only quantities (limits, angles, distances) are evaluated at ``subset`` samples only and read back
through ``gather`` (the pose of sample k is the pose of subset sample gather[k]).
"""
from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from .dynamics import id_detail
from .layout import (M_COND, M_DIST, M_HIGH, M_LOW, M_PJ, M_REACH, M_UJ, NMARGINS, NVALUES, V_DIST, V_LAM, V_PJ,
                     V_UJ, W_LAMD, W_LAMDD)
from .limits import limit_margins

NQ = 11                 # lamd, lamdd, tau, F_Ay, F_Az, T_Ax, T_Ay, T_Az, U_force, UB_force, combined
MARGIN_SPANS = ((M_REACH, 6), (M_LOW, 6), (M_HIGH, 6), (M_UJ, 6), (M_PJ, 6), (M_DIST, 15), (M_COND, 1))


@kernel(inline=True)
def _more(v: float, best: float) -> bool:
    """v replaces the running maximum ``best`` (NaN: nothing seen yet)."""
    return v == v and (best != best or v > best)


@kernel(inline=True)
def _less(v: float, best: float) -> bool:
    return v == v and (best != best or v < best)


@kernel
def reduce_cases(kc: np.ndarray, kg: np.ndarray, poses: np.ndarray, twists: np.ndarray, accels: np.ndarray,
                 subset: np.ndarray, gather: np.ndarray, weights: np.ndarray, stroke_margin: float, ws: np.ndarray,
                 qmax: np.ndarray, qarg: np.ndarray, lmin: np.ndarray, lmax: np.ndarray, lmin_arg: np.ndarray,
                 lmax_arg: np.ndarray, amin: np.ndarray, amax: np.ndarray, aarg: np.ndarray, dmin: np.ndarray,
                 darg: np.ndarray, reach: np.ndarray, wmin: np.ndarray, warg: np.ndarray) -> None:
    """poses, twists, accels (C, T, 6); subset (S,), gather (T,) int; weights (5,): combined-load weights of
    |F_Ay|, |F_Az|, |T_Ax|, |T_Ay|, |T_Az|. Outputs per case c: qmax/qarg (C, NQ, 6) max |quantity| and its
    sample; lmin/lmax (+ _arg) (C, 6) lambda; amin/amax/aarg (C, 2, 6) U-joint and platform-joint angles;
    dmin/darg (C, 15) leg distances; reach (C,) every lambda and tau finite; wmin/warg (C, 7) the worst margin of
    each limit (limits.MARGINS order) and its sample."""
    n_sub = subset.shape[0]
    vbuf, mbuf = np.empty((n_sub, NVALUES)), np.empty((n_sub, NMARGINS))
    tau, f_un, f_bn, axial, zero = np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.zeros(6)
    rf, rt, f_u, f_b = np.empty((6, 2)), np.empty((6, 3)), np.empty((6, 3)), np.empty((6, 3))
    q = np.empty((NQ, 6))
    for c in range(poses.shape[0]):
        for s in range(n_sub):
            limit_margins(kc, kg, poses[c, subset[s]], stroke_margin, ws, vbuf[s], mbuf[s])
        qmax[c], qarg[c], lmin[c], lmax[c], lmin_arg[c], lmax_arg[c] = math.nan, 0, math.nan, math.nan, 0, 0
        amin[c], amax[c], aarg[c], dmin[c], darg[c], wmin[c], warg[c] = math.nan, math.nan, 0, math.nan, 0, math.nan, 0
        reach[c] = True
        for k in range(poses.shape[1]):
            id_detail(kc, kg, poses[c, k], twists[c, k], accels[c, k], zero, ws, tau, rf, rt, f_u, f_un, f_b, f_bn,
                      axial)
            v, m = vbuf[gather[k]], mbuf[gather[k]]
            for i in range(6):
                q[0, i], q[1, i], q[2, i] = ws[0, i, W_LAMD], ws[0, i, W_LAMDD], tau[i]
                q[3, i], q[4, i], q[5, i], q[6, i], q[7, i] = rf[i, 0], rf[i, 1], rt[i, 0], rt[i, 1], rt[i, 2]
                q[8, i], q[9, i] = f_un[i], f_bn[i]
                q[10, i] = (weights[0] * abs(rf[i, 0]) + weights[1] * abs(rf[i, 1]) + weights[2] * abs(rt[i, 0])
                            + weights[3] * abs(rt[i, 1]) + weights[4] * abs(rt[i, 2]))
                lam = v[V_LAM + i]
                if not (math.isfinite(lam) and math.isfinite(tau[i])):
                    reach[c] = False
                for j in range(NQ):
                    a = abs(q[j, i])
                    if _more(a, qmax[c, j, i]):
                        qmax[c, j, i], qarg[c, j, i] = a, k
                if _less(lam, lmin[c, i]):
                    lmin[c, i], lmin_arg[c, i] = lam, k
                if _more(lam, lmax[c, i]):
                    lmax[c, i], lmax_arg[c, i] = lam, k
                for j in range(2):
                    ang = v[V_UJ + i] if j == 0 else v[V_PJ + i]
                    if _less(ang, amin[c, j, i]):
                        amin[c, j, i] = ang
                    if _more(ang, amax[c, j, i]):
                        amax[c, j, i], aarg[c, j, i] = ang, k
            for p in range(15):
                d = v[V_DIST + p]
                if _less(d, dmin[c, p]):
                    dmin[c, p], darg[c, p] = d, k
            for g in range(7):
                o, width = MARGIN_SPANS[g]
                w = m[o]
                for r in range(1, width):                  # the worst component, NaN if any is NaN
                    if not (w == w) or not (m[o + r] == m[o + r]):
                        w = math.nan
                    elif m[o + r] < w:
                        w = m[o + r]
                if _less(w, wmin[c, g]):
                    wmin[c, g], warg[c, g] = w, k
