"""Dynamics of one pose (thesis Ch. 3): full rigid-body and Merlet inverse dynamics, affine terms, forward dynamics,
energy and the balance wrench. Wrenches are (force, moment about the TCP) in the base frame, applied to the platform.

Full model: sliders on their rails, legs as rigid bodies between the U-joint and the platform joint, platform +
payload, gravity and an external wrench; the six axial leg forces t_i follow from the platform's Newton-Euler
equations, a 6x6 system with the columns [n_i; b_i x n_i] (J_p^-T, eq. 2.15).
"""
from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from .bodies import body_wrench, leg_normal_force
from .fk import fk_pose
from .geometry import chain_accel, chain_ik, chain_velocity, chains_rates, jinv_rows, pose_ik, rotation
from .layout import (AX, AY, AZ, BODY, CO, G_U, GX, GY, GZ, INV_LEN, INV_LEN2, LEG_J, LEG_M, LEG_S, MERLET_K,
                     PAYLOAD, RF, SL_M, UX, UY, UZ, W_BX, W_BY, W_BZ, W_DISC, W_EDDX, W_EDDY, W_EDDZ, W_EDX, W_EDY,
                     W_EDZ, W_EX, W_EY, W_EZ, W_FX, W_FY, W_FZ, W_LAM, W_LAMD, W_LAMDD, W_LX, W_LY, W_LZ, W_NX, W_NY,
                     W_IEU, W_NZ, W_Q)
from .linalg import solve, solve_into


@kernel(inline=True)
def _add_force(Fx: float, Fy: float, Fz: float, Mx: float, My: float, Mz: float, fx: float, fy: float, fz: float,
               bx: float, by: float, bz: float) -> tuple:
    """The running sum (F, M) of the legs' forces f at B_i and their moments b_i x f about the TCP."""
    return (Fx + fx, Fy + fy, Fz + fz, Mx + (by * fz - bz * fy), My + (bz * fx - bx * fz), Mz + (bx * fy - by * fx))


@kernel
def _platform_system(kc: np.ndarray, kg: np.ndarray, R: tuple, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                     wrench: np.ndarray, ws: np.ndarray, col: int, fresh: bool) -> None:
    """One pass over the chains (IK, rates, leg normal forces) and the platform's equations for the axial forces:
    sum_i t_i [n_i; b_i x n_i] = wrench - (T_1 S-dd + T_2) - sum_i [f_Bi,perp; b_i x f_Bi,perp], the matrix into
    ws[1][:, :6], the right-hand side into column 6 + ``col``. Per chain into ws[0]: lambda, e, b, rates, n,
    f_B,perp, the leg load, and (column W_Q + ``col``) tau_i without its axial-force share. ``fresh`` False:
    IK and velocities of the same pose and twist are already in ws[0] (another acceleration, affine_terms)."""
    gx, gy, gz = kg[GX], kg[GY], kg[GZ]
    M = ws[1]
    Fx = Fy = Fz = Mx = My = Mz = 0.0
    for i in range(6):
        c, w = kc[i], ws[0, i]
        if fresh:
            lam, ex, ey, ez, bx, by, bz, disc = chain_ik(c, R, pose[0], pose[1], pose[2])
            lamd, edx, edy, edz, inv_eu = chain_velocity(c, ex, ey, ez, bx, by, bz, twist)
            w[W_LAM], w[W_EX], w[W_EY], w[W_EZ], w[W_BX], w[W_BY], w[W_BZ] = lam, ex, ey, ez, bx, by, bz
            w[W_DISC], w[W_LAMD], w[W_EDX], w[W_EDY], w[W_EDZ], w[W_IEU] = disc, lamd, edx, edy, edz, inv_eu
        else:
            ex, ey, ez, bx, by, bz = w[W_EX], w[W_EY], w[W_EZ], w[W_BX], w[W_BY], w[W_BZ]
            edx, edy, edz, inv_eu = w[W_EDX], w[W_EDY], w[W_EDZ], w[W_IEU]
        lamdd, qx, qy, qz = chain_accel(c, ex, ey, ez, bx, by, bz, edx, edy, edz, inv_eu, twist, accel)
        fx, fy, fz, Lx, Ly, Lz = leg_normal_force(c, ex, ey, ez, qx, qy, qz, lamdd, gx, gy, gz)
        inv_l = c[INV_LEN]
        nx, ny, nz = ex * inv_l, ey * inv_l, ez * inv_l
        M[0, i], M[1, i], M[2, i] = nx, ny, nz
        M[3, i], M[4, i], M[5, i] = by * nz - bz * ny, bz * nx - bx * nz, bx * ny - by * nx
        Fx, Fy, Fz, Mx, My, Mz = _add_force(Fx, Fy, Fz, Mx, My, Mz, fx, fy, fz, bx, by, bz)
        w[W_LAMDD], w[W_NX], w[W_NY], w[W_NZ] = lamdd, nx, ny, nz
        w[W_FX], w[W_FY], w[W_FZ], w[W_LX], w[W_LY], w[W_LZ] = fx, fy, fz, Lx, Ly, Lz
        w[W_Q + col] = (c[SL_M] * (lamdd - c[G_U]) + (Lx - fx) * c[UX] + (Ly - fy) * c[UY] + (Lz - fz) * c[UZ])
    W = body_wrench(R, twist, accel, kg, BODY, gx, gy, gz)
    M[0, 6 + col] = wrench[0] - W[0] - Fx
    M[1, 6 + col] = wrench[1] - W[1] - Fy
    M[2, 6 + col] = wrench[2] - W[2] - Fz
    M[3, 6 + col] = wrench[3] - W[3] - Mx
    M[4, 6 + col] = wrench[4] - W[4] - My
    M[5, 6 + col] = wrench[5] - W[5] - Mz


@kernel
def tau_full(kc: np.ndarray, kg: np.ndarray, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
             wrench: np.ndarray, ws: np.ndarray, tau: np.ndarray) -> bool:
    """Actuating forces tau_i along the rails of the full model: tau_i = m_s (lamdd - g.u) + (slider -> leg force
    at A_i0).u with that force = m_l (a_c - g) - f_B,perp - t_i n_i. The axial forces t_i stay in ws[1][:, 6]."""
    R = rotation(pose[3], pose[4], pose[5])
    _platform_system(kc, kg, R, pose, twist, accel, wrench, ws, 0, True)
    ok = solve(ws[1], 1)
    for i in range(6):
        c, w = kc[i], ws[0, i]
        t = ws[1, i, 6] if ok else math.nan
        tau[i] = w[W_Q] - t * (w[W_NX] * c[UX] + w[W_NY] * c[UY] + w[W_NZ] * c[UZ])
    return ok


@kernel
def id_detail(kc: np.ndarray, kg: np.ndarray, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
              wrench: np.ndarray, ws: np.ndarray, tau: np.ndarray, rail_force: np.ndarray, rail_torque: np.ndarray,
              f_u: np.ndarray, f_u_norm: np.ndarray, f_b: np.ndarray, f_b_norm: np.ndarray, axial: np.ndarray) -> None:
    """Full model plus the slider constraint reactions (thesis 4.5-4.6) and the joint forces.

    f_u: leg -> slider at the U-joint; f_b: platform -> leg at B_i; axial: its component along n_i. Rail force
    F = (m_s lamdd - tau) u - f_u - m_s g in the rail frame (y', z'); rail torque = carriage offset x f_u."""
    tau_full(kc, kg, pose, twist, accel, wrench, ws, tau)
    gx, gy, gz = kg[GX], kg[GY], kg[GZ]
    for i in range(6):
        c, w = kc[i], ws[0, i]
        t = ws[1, i, 6] if tau[i] == tau[i] else math.nan
        nx, ny, nz = w[W_NX], w[W_NY], w[W_NZ]
        ux, uy, uz = -(w[W_LX] - w[W_FX] - t * nx), -(w[W_LY] - w[W_FY] - t * ny), -(w[W_LZ] - w[W_FZ] - t * nz)
        bx, by, bz = w[W_FX] + t * nx, w[W_FY] + t * ny, w[W_FZ] + t * nz
        f_u[i, 0], f_u[i, 1], f_u[i, 2] = ux, uy, uz
        f_b[i, 0], f_b[i, 1], f_b[i, 2] = bx, by, bz
        f_u_norm[i] = math.sqrt(ux * ux + uy * uy + uz * uz)
        f_b_norm[i] = math.sqrt(bx * bx + by * by + bz * bz)
        axial[i] = t
        ms, k = c[SL_M], c[SL_M] * w[W_LAMDD] - tau[i]
        Fx, Fy, Fz = k * c[UX] - ux - ms * gx, k * c[UY] - uy - ms * gy, k * c[UZ] - uz - ms * gz
        ox, oy, oz = c[CO], c[CO + 1], c[CO + 2]
        Tx, Ty, Tz = oy * uz - oz * uy, oz * ux - ox * uz, ox * uy - oy * ux
        for a in range(3):
            r = RF + 3 * a
            if a > 0:
                rail_force[i, a - 1] = c[r] * Fx + c[r + 1] * Fy + c[r + 2] * Fz
            rail_torque[i, a] = c[r] * Tx + c[r + 1] * Ty + c[r + 2] * Tz


@kernel
def tau_merlet(kc: np.ndarray, kg: np.ndarray, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
               wrench: np.ndarray, ws: np.ndarray, tau: np.ndarray) -> None:
    """Merlet's model (eq. 3.1-3.29): tau = J^T (T_1 - V_1) X-dd + J^T (T_2 - V_2), the external wrench
    subtracted: massless sliders, each leg reduced to f_N = -3 J_i / l^2 gamma_NB (3.19, 3.21) at B_i.
    Solved as (J^-1)^T tau = sigma (3.7), the form that eq. 2.17 and the power balance require."""
    gx, gy, gz = kg[GX], kg[GY], kg[GZ]
    R = pose_ik(kc, pose, ws[0])
    chains_rates(kc, ws[0], twist, accel, True)
    M = ws[1]
    jinv_rows(kc, ws[0], ws[2])
    Fx = Fy = Fz = Mx = My = Mz = 0.0
    for i in range(6):
        c, w = kc[i], ws[0, i]
        for k in range(6):
            M[k, i] = ws[2, i, k]                # (J^-1)^T
        inv_l = c[INV_LEN]
        nx, ny, nz = w[W_EX] * inv_l, w[W_EY] * inv_l, w[W_EZ] * inv_l
        aBx, aBy, aBz = w[W_EDDX] + w[W_LAMDD] * c[UX], w[W_EDDY] + w[W_LAMDD] * c[UY], w[W_EDDZ] + w[W_LAMDD] * c[UZ]
        an = aBx * nx + aBy * ny + aBz * nz
        k3 = c[MERLET_K]
        fx, fy, fz = k3 * (aBx - an * nx), k3 * (aBy - an * ny), k3 * (aBz - an * nz)
        bx, by, bz = w[W_BX], w[W_BY], w[W_BZ]
        Fx, Fy, Fz, Mx, My, Mz = _add_force(Fx, Fy, Fz, Mx, My, Mz, fx, fy, fz, bx, by, bz)
    W = body_wrench(R, twist, accel, kg, BODY, gx, gy, gz)
    M[0, 6], M[1, 6], M[2, 6] = W[0] - Fx - wrench[0], W[1] - Fy - wrench[1], W[2] - Fz - wrench[2]
    M[3, 6], M[4, 6], M[5, 6] = W[3] - Mx - wrench[3], W[4] - My - wrench[4], W[5] - Mz - wrench[5]
    solve_into(M, tau)


@kernel
def affine_terms(kc: np.ndarray, kg: np.ndarray, pose: np.ndarray, twist: np.ndarray, wrench: np.ndarray,
                 ws: np.ndarray, A: np.ndarray, b: np.ndarray) -> bool:
    """tau = A S-dd + b of the full model (tau is affine in the platform acceleration): seven accelerations
    (0, e_1 .. e_6) through one factorisation of the platform system."""
    R = rotation(pose[3], pose[4], pose[5])
    acc = np.zeros(6)
    for j in range(7):
        if j > 0:
            acc[j - 1] = 1.0
        if j > 1:
            acc[j - 2] = 0.0
        _platform_system(kc, kg, R, pose, twist, acc, wrench, ws, j, j == 0)
    ok = solve(ws[1], 7)
    for i in range(6):
        w, c = ws[0, i], kc[i]
        nu = w[W_NX] * c[UX] + w[W_NY] * c[UY] + w[W_NZ] * c[UZ]
        b[i] = w[W_Q] - ws[1, i, 6] * nu if ok else math.nan
        for j in range(6):
            A[i, j] = (w[W_Q + 1 + j] - ws[1, i, 7 + j] * nu) - b[i]
    return ok


@kernel
def _solve_jinv(kc: np.ndarray, ws: np.ndarray, out: np.ndarray) -> bool:
    """out = J ws[1][:, 6]: solves J^-1 x = the right-hand side already in ws[1][:, 6] (jinv_rows writes only
    ws[1][:, :6]), for the IK in ws[0]."""
    M = ws[1]
    jinv_rows(kc, ws[0], M)
    return solve_into(M, out)


@kernel
def twist_from_sliders(kc: np.ndarray, pose: np.ndarray, lamd: np.ndarray, ws: np.ndarray, out: np.ndarray) -> bool:
    """Platform twist S-d = J lamd (solves J^-1 S-d = lamd, eq. 2.18)."""
    pose_ik(kc, pose, ws[0])
    for i in range(6):
        ws[1, i, 6] = lamd[i]
    return _solve_jinv(kc, ws, out)


@kernel
def accel_from_sliders(kc: np.ndarray, pose: np.ndarray, twist: np.ndarray, lamdd: np.ndarray, ws: np.ndarray,
                       out: np.ndarray) -> bool:
    """Platform acceleration S-dd = J (lamdd - d(J^-1)/dt S-d) (eq. 2.19 solved for S-dd)."""
    pose_ik(kc, pose, ws[0])
    chains_rates(kc, ws[0], twist, np.zeros(6), True)
    for i in range(6):
        ws[1, i, 6] = lamdd[i] - ws[0, i, W_LAMDD]
    return _solve_jinv(kc, ws, out)


@kernel
def forward_dynamics(kc: np.ndarray, kg: np.ndarray, lam: np.ndarray, lamd: np.ndarray, tau: np.ndarray,
                     wrench: np.ndarray, guess: np.ndarray, tol: float, max_iter: int, ws: np.ndarray,
                     lamdd: np.ndarray, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> bool:
    """The forward dynamic problem (eq. 3.28) on the full model: pose by FK (warm start ``guess``), S-d = J lamd,
    S-dd = A^-1 (tau - b), lamdd by eq. 2.19. False when FK does not converge (outputs then undefined)."""
    _, res = fk_pose(kc, lam, guess, tol, max_iter, ws, pose)
    if not res <= tol:
        return False
    twist_from_sliders(kc, pose, lamd, ws, twist)
    S = ws[2]
    affine_terms(kc, kg, pose, twist, wrench, ws, S, ws[3, 0])
    for i in range(6):
        S[i, 6] = tau[i] - ws[3, 0, i]
    ok = solve_into(S, accel)
    chains_rates(kc, ws[0], twist, accel, True)           # ws still holds the IK of ``pose`` (affine_terms)
    for i in range(6):
        lamdd[i] = ws[0, i, W_LAMDD]
    return ok


@kernel
def energy(kc: np.ndarray, kg: np.ndarray, pose: np.ndarray, twist: np.ndarray, ws: np.ndarray) -> tuple:
    """(kinetic, potential) energy of the full model [J]: sliders, legs (translation of the COM, rotation
    omega_l = e x e-dot / l^2 without spin), platform + payload."""
    gx, gy, gz = kg[GX], kg[GY], kg[GZ]
    R = pose_ik(kc, pose, ws[0])
    chains_rates(kc, ws[0], twist, twist, False)
    ke = 0.0
    pe = 0.0
    for i in range(6):
        c, w = kc[i], ws[0, i]
        s, lamd = c[LEG_S], w[W_LAMD]
        vx, vy, vz = lamd * c[UX] + s * w[W_EDX], lamd * c[UY] + s * w[W_EDY], lamd * c[UZ] + s * w[W_EDZ]
        ex, ey, ez, qx, qy, qz = w[W_EX], w[W_EY], w[W_EZ], w[W_EDX], w[W_EDY], w[W_EDZ]
        ox, oy, oz = ey * qz - ez * qy, ez * qx - ex * qz, ex * qy - ey * qx
        ke += 0.5 * (c[SL_M] * lamd * lamd + c[LEG_M] * (vx * vx + vy * vy + vz * vz)
                     + c[LEG_J] * (ox * ox + oy * oy + oz * oz) * c[INV_LEN2] * c[INV_LEN2])
        a0x, a0y, a0z = c[AX] + w[W_LAM] * c[UX], c[AY] + w[W_LAM] * c[UY], c[AZ] + w[W_LAM] * c[UZ]
        pe -= gx * (c[SL_M] * a0x + c[LEG_M] * (a0x + s * ex))
        pe -= gy * (c[SL_M] * a0y + c[LEG_M] * (a0y + s * ey))
        pe -= gz * (c[SL_M] * a0z + c[LEG_M] * (a0z + s * ez))
    o = BODY
    m, cx, cy, cz = kg[o], kg[o + 1], kg[o + 2], kg[o + 3]
    rx, ry, rz = R[0] * cx + R[1] * cy + R[2] * cz, R[3] * cx + R[4] * cy + R[5] * cz, R[6] * cx + R[7] * cy + R[8] * cz
    wx, wy, wz = twist[3], twist[4], twist[5]
    vGx, vGy, vGz = twist[0] + wy * rz - wz * ry, twist[1] + wz * rx - wx * rz, twist[2] + wx * ry - wy * rx
    px, py, pz = R[0] * wx + R[3] * wy + R[6] * wz, R[1] * wx + R[4] * wy + R[7] * wz, R[2] * wx + R[5] * wy + R[8] * wz
    Ixx, Ixy, Ixz, Iyy, Iyz, Izz = kg[o + 4], kg[o + 5], kg[o + 6], kg[o + 7], kg[o + 8], kg[o + 9]
    ke += 0.5 * m * (vGx * vGx + vGy * vGy + vGz * vGz)
    ke += 0.5 * (px * (Ixx * px + Ixy * py + Ixz * pz) + py * (Ixy * px + Iyy * py + Iyz * pz)
                 + pz * (Ixz * px + Iyz * py + Izz * pz))
    pe -= m * (gx * (pose[0] + rx) + gy * (pose[1] + ry) + gz * (pose[2] + rz))
    return ke, pe


@kernel
def balance_wrench(kc: np.ndarray, kg: np.ndarray, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray,
                   aero: np.ndarray, platform_frame: bool, out: np.ndarray) -> None:
    """Wrench (about the TCP) the payload exerts on the platform through a balance at the TCP: the aerodynamic
    wrench on the payload minus the payload's inertial and weight wrench (eq. 3.10 for the payload); base frame,
    or platform frame when ``platform_frame``."""
    R = rotation(pose[3], pose[4], pose[5])
    W = body_wrench(R, twist, accel, kg, PAYLOAD, kg[GX], kg[GY], kg[GZ])
    w = (aero[0] - W[0], aero[1] - W[1], aero[2] - W[2], aero[3] - W[3], aero[4] - W[4], aero[5] - W[5])
    if platform_frame:
        for k in (0, 3):
            out[k] = R[0] * w[k] + R[3] * w[k + 1] + R[6] * w[k + 2]
            out[k + 1] = R[1] * w[k] + R[4] * w[k + 1] + R[7] * w[k + 2]
            out[k + 2] = R[2] * w[k] + R[5] * w[k + 1] + R[8] * w[k + 2]
    else:
        for k in range(6):
            out[k] = w[k]
