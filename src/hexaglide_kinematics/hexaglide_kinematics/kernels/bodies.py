"""Newton-Euler terms of the bodies (thesis Ch. 3): the legs' normal forces and a rigid body's required wrench."""
from __future__ import annotations

import numpy as np

from ..jit import kernel
from .layout import INV_LEN2, LEG_J, LEG_M, LEG_S, UX, UY, UZ


@kernel(inline=True)
def leg_normal_force(c: np.ndarray, ex: float, ey: float, ez: float, qx: float, qy: float, qz: float, lamdd: float,
                     gx: float, gy: float, gz: float) -> tuple:
    """Newton-Euler of one leg about its U-joint centre -> the platform's force on the leg normal to it at B_i.

    e = l n, q = e-ddot, lamdd of the chain (geometry.chain_rates). Both joints are the Fig. 4-6c arrangement (no
    joint moment) and the axisymmetric leg carries no spin, so omega_l-dot = e x e-ddot / l^2 and
    M_A = J w_l-dot + s e x m_l (a_c - g) with a_c = lamdd u + s e-ddot the COM acceleration; f_B,perp = M_A x e / l^2.
    Returns (f_B,perp (3), leg load m_l (a_c - g) (3))."""
    ml, Jp, s, il2 = c[LEG_M], c[LEG_J], c[LEG_S], c[INV_LEN2]
    Lx = ml * (lamdd * c[UX] + s * qx - gx)
    Ly = ml * (lamdd * c[UY] + s * qy - gy)
    Lz = ml * (lamdd * c[UZ] + s * qz - gz)
    Mx = Jp * (ey * qz - ez * qy) * il2 + s * (ey * Lz - ez * Ly)
    My = Jp * (ez * qx - ex * qz) * il2 + s * (ez * Lx - ex * Lz)
    Mz = Jp * (ex * qy - ey * qx) * il2 + s * (ex * Ly - ey * Lx)
    return (My * ez - Mz * ey) * il2, (Mz * ex - Mx * ez) * il2, (Mx * ey - My * ex) * il2, Lx, Ly, Lz


@kernel(inline=True)
def body_wrench(R: tuple, twist: np.ndarray, accel: np.ndarray, kg: np.ndarray, o: int, gx: float, gy: float,
                gz: float) -> tuple:
    """Wrench about the TCP that moves a rigid body (eq. 3.10-3.15: T_1 X-dd + T_2), base frame.

    kg[o:o+10] = mass, COM from the TCP (platform frame), Ixx Ixy Ixz Iyy Iyz Izz about the COM (platform axes).
    F = m (a_G - g) with a_G = a + w-dot x r + w x (w x r) (3.11); M = I_G w-dot + w x I_G w + r x F, the
    rotational part evaluated in platform axes and rotated back."""
    m, cx, cy, cz = kg[o], kg[o + 1], kg[o + 2], kg[o + 3]
    Ixx, Ixy, Ixz, Iyy, Iyz, Izz = kg[o + 4], kg[o + 5], kg[o + 6], kg[o + 7], kg[o + 8], kg[o + 9]
    wx, wy, wz = twist[3], twist[4], twist[5]
    ax, ay, az, dwx, dwy, dwz = accel[0], accel[1], accel[2], accel[3], accel[4], accel[5]
    rx = R[0] * cx + R[1] * cy + R[2] * cz
    ry = R[3] * cx + R[4] * cy + R[5] * cz
    rz = R[6] * cx + R[7] * cy + R[8] * cz
    wrx, wry, wrz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
    aGx = ax + (dwy * rz - dwz * ry) + (wy * wrz - wz * wry)
    aGy = ay + (dwz * rx - dwx * rz) + (wz * wrx - wx * wrz)
    aGz = az + (dwx * ry - dwy * rx) + (wx * wry - wy * wrx)
    Fx, Fy, Fz = m * (aGx - gx), m * (aGy - gy), m * (aGz - gz)
    pwx = R[0] * wx + R[3] * wy + R[6] * wz              # omega, omega-dot in platform axes (R^T)
    pwy = R[1] * wx + R[4] * wy + R[7] * wz
    pwz = R[2] * wx + R[5] * wy + R[8] * wz
    pdx = R[0] * dwx + R[3] * dwy + R[6] * dwz
    pdy = R[1] * dwx + R[4] * dwy + R[7] * dwz
    pdz = R[2] * dwx + R[5] * dwy + R[8] * dwz
    Iwx = Ixx * pwx + Ixy * pwy + Ixz * pwz
    Iwy = Ixy * pwx + Iyy * pwy + Iyz * pwz
    Iwz = Ixz * pwx + Iyz * pwy + Izz * pwz
    Mbx = Ixx * pdx + Ixy * pdy + Ixz * pdz + (pwy * Iwz - pwz * Iwy)
    Mby = Ixy * pdx + Iyy * pdy + Iyz * pdz + (pwz * Iwx - pwx * Iwz)
    Mbz = Ixz * pdx + Iyz * pdy + Izz * pdz + (pwx * Iwy - pwy * Iwx)
    Mx = R[0] * Mbx + R[1] * Mby + R[2] * Mbz
    My = R[3] * Mbx + R[4] * Mby + R[5] * Mbz
    Mz = R[6] * Mbx + R[7] * Mby + R[8] * Mbz
    return (Fx, Fy, Fz, Mx + (ry * Fz - rz * Fy), My + (rz * Fx - rx * Fz), Mz + (rx * Fy - ry * Fx))
