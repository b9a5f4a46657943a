"""Operator-only kernels of the Hexaglide kinematics and full dynamics.

Every function here uses nothing but ``+ - * /`` and the ``sqrt/sin/cos`` it is handed, so the SAME code runs

* on numpy arrays in structure-of-arrays layout (pose components of shape ``(..., 1)``, chain constants of shape
  ``(6,)``, results ``(..., 6)``) for batches, and
* on Python floats, one chain at a time, for the single pose of the real-time cycle, where numpy's per-call
  overhead (~1-25 us per call on small arrays) would cost ten times the arithmetic.

Vectors are plain tuples of components. Equation numbers refer to the thesis.
"""
from __future__ import annotations

import math
from typing import Any, Callable, Sequence

Num = Any   # float or numpy array


def rotation(sin: Callable, cos: Callable, roll: Num, pitch: Num, yaw: Num) -> tuple:
    """Row-major entries of R = Rz(yaw) Ry(pitch) Rx(roll) (App. B)."""
    ca, sa, cb, sb, cg, sg = cos(roll), sin(roll), cos(pitch), sin(pitch), cos(yaw), sin(yaw)
    return (cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa,
            sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa,
            -sb, cb * sa, cb * ca)


def rot_apply(R: tuple, x: Num, y: Num, z: Num) -> tuple:
    return (R[0] * x + R[1] * y + R[2] * z, R[3] * x + R[4] * y + R[5] * z, R[6] * x + R[7] * y + R[8] * z)


def rot_apply_t(R: tuple, x: Num, y: Num, z: Num) -> tuple:
    return (R[0] * x + R[3] * y + R[6] * z, R[1] * x + R[4] * y + R[7] * z, R[2] * x + R[5] * y + R[8] * z)


def chain_ik(R: tuple, p: tuple, c: tuple, sqrt: Callable) -> tuple:
    """IK of one chain (or all chains at once in SoA): eq. 2.4, 2.8 generalised to any rail u_i, 2.16.

    c = (Ax, Ay, Az, bpx, bpy, bpz, ux, uy, uz, l, h). Returns (lam, e (3), b (3), disc); e = l n = A_i0 B_i.
    """
    Ax, Ay, Az, bpx, bpy, bpz, ux, uy, uz, l, h = c
    bx, by, bz = rot_apply(R, bpx, bpy, bpz)
    dx, dy, dz = p[0] + bx - Ax, p[1] + by - Ay, p[2] + bz - Az
    du = dx * ux + dy * uy + dz * uz
    disc = l * l - (dx * dx + dy * dy + dz * dz) + du * du
    lam = du + h * sqrt(disc)
    return lam, (dx - lam * ux, dy - lam * uy, dz - lam * uz), (bx, by, bz), disc


def jinv_row(e: tuple, b: tuple, c: tuple) -> tuple:
    """Row of J^-1 = J_q^-1 J_p^-1: [n^T, (b x n)^T] / (n . u) (eq. 2.14-2.17), written with e = l n."""
    ex, ey, ez = e
    bx, by, bz = b
    eu = ex * c[6] + ey * c[7] + ez * c[8]
    return (ex / eu, ey / eu, ez / eu, (by * ez - bz * ey) / eu, (bz * ex - bx * ez) / eu, (bx * ey - by * ex) / eu)


def chain_velocity(e: tuple, b: tuple, c: tuple, twist: tuple) -> Num:
    """Slider velocity lamd = e.(v + w x b) / e.u (eq. 2.18, the row of J^-1 times S-dot)."""
    ex, ey, ez = e
    bx, by, bz = b
    vx, vy, vz, wx, wy, wz = twist
    return ((ex * (vx + wy * bz - wz * by) + ey * (vy + wz * bx - wx * bz) + ez * (vz + wx * by - wy * bx))
            / (ex * c[6] + ey * c[7] + ez * c[8]))


def chain_rates(e: tuple, b: tuple, c: tuple, twist: tuple, accel: tuple) -> tuple:
    """Slider velocity and acceleration from |e|^2 = l^2 (eq. 2.9c/2.18 and 2.19 in closed form).

    lamd = e.vB / e.u; lamdd = (e.aB + |e-dot|^2) / e.u with vB, aB of eq. 3.16. Returns (lamd, lamdd, edot, eddot).
    """
    ex, ey, ez = e
    bx, by, bz = b
    ux, uy, uz = c[6], c[7], c[8]
    vx, vy, vz, wx, wy, wz = twist
    ax, ay, az, dwx, dwy, dwz = accel
    wbx, wby, wbz = wy * bz - wz * by, wz * bx - wx * bz, wx * by - wy * bx
    vBx, vBy, vBz = vx + wbx, vy + wby, vz + wbz
    aBx = ax + (dwy * bz - dwz * by) + (wy * wbz - wz * wby)
    aBy = ay + (dwz * bx - dwx * bz) + (wz * wbx - wx * wbz)
    aBz = az + (dwx * by - dwy * bx) + (wx * wby - wy * wbx)
    eu = ex * ux + ey * uy + ez * uz
    lamd = (ex * vBx + ey * vBy + ez * vBz) / eu
    edx, edy, edz = vBx - lamd * ux, vBy - lamd * uy, vBz - lamd * uz
    lamdd = (ex * aBx + ey * aBy + ez * aBz + edx * edx + edy * edy + edz * edz) / eu
    return lamd, lamdd, (edx, edy, edz), (aBx - lamdd * ux, aBy - lamdd * uy, aBz - lamdd * uz)


def leg_normal_force(e: tuple, eddot: tuple, lamdd: Num, c: tuple, m: tuple, g: tuple) -> tuple:
    """Newton-Euler of a leg about its U-joint centre -> force of the platform on the leg normal to it at B_i.

    m = (leg mass, leg inertia about the COM perpendicular to the leg, COM fraction from the slider, l^2).
    The leg has no spin (Fig. 4-6c joints, axisymmetric leg), so omega_l-dot = e x e-ddot / l^2 and
    M_A = J w_l-dot + s e x m_l (a_c - g); f_B,perp = M_A x e / l^2. Returns (fBp (3), leg load m_l (a_c - g) (3)).
    """
    ex, ey, ez = e
    qx, qy, qz = eddot
    ml, Jp, s, l2 = m
    ux, uy, uz = c[6], c[7], c[8]
    Lx = ml * (lamdd * ux + s * qx - g[0])
    Ly = ml * (lamdd * uy + s * qy - g[1])
    Lz = ml * (lamdd * uz + s * qz - g[2])
    Mx = Jp * (ey * qz - ez * qy) / l2 + s * (ey * Lz - ez * Ly)
    My = Jp * (ez * qx - ex * qz) / l2 + s * (ez * Lx - ex * Lz)
    Mz = Jp * (ex * qy - ey * qx) / l2 + s * (ex * Ly - ey * Lx)
    return ((My * ez - Mz * ey) / l2, (Mz * ex - Mx * ez) / l2, (Mx * ey - My * ex) / l2), (Lx, Ly, Lz)


def body_wrench(R: tuple, twist: tuple, accel: tuple, body: tuple, g: tuple) -> tuple:
    """Wrench about the TCP needed to move a rigid body (eq. 3.10-3.15, T_1 X-dd + T_2).

    body = (mass, cx, cy, cz (COM from the TCP, platform frame), Ixx, Ixy, Ixz, Iyy, Iyz, Izz (about the COM,
    platform axes)). F = m (a_G - g), a_G = a + w-dot x r + w x (w x r) (3.11); M = I_G w-dot + w x I_G w + r x F,
    evaluated in platform axes and rotated back.
    """
    m, cx, cy, cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz = body
    vx, vy, vz, wx, wy, wz = twist
    ax, ay, az, dwx, dwy, dwz = accel
    rx, ry, rz = rot_apply(R, cx, cy, cz)
    wrx, wry, wrz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
    aGx = ax + (dwy * rz - dwz * ry) + (wy * wrz - wz * wry)
    aGy = ay + (dwz * rx - dwx * rz) + (wz * wrx - wx * wrz)
    aGz = az + (dwx * ry - dwy * rx) + (wx * wry - wy * wrx)
    Fx, Fy, Fz = m * (aGx - g[0]), m * (aGy - g[1]), m * (aGz - g[2])
    pwx, pwy, pwz = rot_apply_t(R, wx, wy, wz)
    pdx, pdy, pdz = rot_apply_t(R, dwx, dwy, dwz)
    Iwx, Iwy, Iwz = Ixx * pwx + Ixy * pwy + Ixz * pwz, Ixy * pwx + Iyy * pwy + Iyz * pwz, Ixz * pwx + Iyz * pwy + Izz * pwz
    Mbx = Ixx * pdx + Ixy * pdy + Ixz * pdz + (pwy * Iwz - pwz * Iwy)
    Mby = Ixy * pdx + Iyy * pdy + Iyz * pdz + (pwz * Iwx - pwx * Iwz)
    Mbz = Ixz * pdx + Iyz * pdy + Izz * pdz + (pwx * Iwy - pwy * Iwx)
    Mx, My, Mz = rot_apply(R, Mbx, Mby, Mbz)
    return (Fx, Fy, Fz, Mx + (ry * Fz - rz * Fy), My + (rz * Fx - rx * Fz), Mz + (rx * Fy - ry * Fx))


def solve6(A: list, bvec: list) -> list:
    """Solve a 6x6 system (list of rows) by Gaussian elimination with partial pivoting, in Python floats.

    Raises ZeroDivisionError for a singular matrix."""
    M = [[*row, bi] for row, bi in zip(A, bvec)]
    for k in range(6):
        piv, best = k, abs(M[k][k])
        for r in range(k + 1, 6):
            v = abs(M[r][k])
            if v > best:
                piv, best = r, v
        if best == 0.0:
            raise ZeroDivisionError("singular 6x6 system")
        if piv != k:
            M[k], M[piv] = M[piv], M[k]
        rk = M[k]
        inv = 1.0 / rk[k]
        for r in range(k + 1, 6):
            row = M[r]
            f = row[k] * inv
            for j in range(k + 1, 7):
                row[j] -= f * rk[j]
    x = [0.0] * 6
    for k in range(5, -1, -1):
        rk = M[k]
        s = rk[6]
        for j in range(k + 1, 6):
            s -= rk[j] * x[j]
        x[k] = s / rk[k]
    return x


def safe_sqrt(x: float) -> float:
    """math.sqrt that returns NaN for a negative argument (a leg that cannot reach)."""
    return math.sqrt(x) if x >= 0.0 else math.nan


def rotvec_rotation(R: tuple, dwx: float, dwy: float, dwz: float) -> tuple:
    """exp([dw]x) R (Rodrigues), Python floats."""
    th2 = dwx * dwx + dwy * dwy + dwz * dwz
    if th2 < 1e-16:
        a, bb = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        th = math.sqrt(th2)
        a, bb = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    xx, yy, zz, xy, xz, yz = dwx * dwx, dwy * dwy, dwz * dwz, dwx * dwy, dwx * dwz, dwy * dwz
    E = (1.0 - bb * (yy + zz), -a * dwz + bb * xy, a * dwy + bb * xz,
         a * dwz + bb * xy, 1.0 - bb * (xx + zz), -a * dwx + bb * yz,
         -a * dwy + bb * xz, a * dwx + bb * yz, 1.0 - bb * (xx + yy))
    return (E[0] * R[0] + E[1] * R[3] + E[2] * R[6], E[0] * R[1] + E[1] * R[4] + E[2] * R[7],
            E[0] * R[2] + E[1] * R[5] + E[2] * R[8],
            E[3] * R[0] + E[4] * R[3] + E[5] * R[6], E[3] * R[1] + E[4] * R[4] + E[5] * R[7],
            E[3] * R[2] + E[4] * R[5] + E[5] * R[8],
            E[6] * R[0] + E[7] * R[3] + E[8] * R[6], E[6] * R[1] + E[7] * R[4] + E[8] * R[7],
            E[6] * R[2] + E[7] * R[5] + E[8] * R[8])


def rpy_of(R: Sequence[float]) -> tuple:
    """(roll, pitch, yaw) of a row-major rotation (Python floats)."""
    return (math.atan2(R[7], R[8]), math.atan2(-R[6], math.hypot(R[0], R[3])), math.atan2(R[3], R[0]))
