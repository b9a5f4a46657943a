"""Rotations for the Hexaglide (thesis Appendix B), vectorized over leading batch dimensions: the one rotation
module of the project (the compiled kernels write R = Rz Ry Rx out in kernels/geometry.py).

Convention (docs/physics.md, thesis App. B): roll alpha, pitch beta, yaw gamma about the *fixed* x, y, z axes,
``R = Rz(gamma) @ Ry(beta) @ Rx(alpha)``. Quaternions are ``(x, y, z, w)`` like geometry_msgs. Angular velocity
omega is expressed in the base frame (``Omega = dR/dt R^T``, eq. B.14-B.15).
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "skew", "cross", "rpy_to_matrix", "rotate", "matrix_to_rpy", "rpy_to_quat", "quat_to_rpy", "quat_to_matrix",
    "matrix_to_quat", "rate_matrix", "omega_from_rpy_rates", "rpy_rates_from_omega", "omega_dot_from_rpy",
    "rotvec_to_matrix", "matrix_to_rotvec",
]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (faster than np.cross for small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(v) @ w == v x w`` (the thesis' overbar notation, e.g. GC-bar in 3.12)."""
    v = np.asarray(v, dtype=float)
    z = np.zeros_like(v[..., 0])
    return np.stack((
        np.stack((z, -v[..., 2], v[..., 1]), axis=-1),
        np.stack((v[..., 2], z, -v[..., 0]), axis=-1),
        np.stack((-v[..., 1], v[..., 0], z), axis=-1),
    ), axis=-2)


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """R = Rz(gamma) Ry(beta) Rx(alpha) for rpy = (..., 3) [rad] (Tait-Bryan about fixed axes, App. B)."""
    rpy = np.asarray(rpy, dtype=float)
    ca, cb, cg = np.cos(rpy[..., 0]), np.cos(rpy[..., 1]), np.cos(rpy[..., 2])
    sa, sb, sg = np.sin(rpy[..., 0]), np.sin(rpy[..., 1]), np.sin(rpy[..., 2])
    return np.stack((
        np.stack((cg * cb, cg * sb * sa - sg * ca, cg * sb * ca + sg * sa), axis=-1),
        np.stack((sg * cb, sg * sb * sa + cg * ca, sg * sb * ca - cg * sa), axis=-1),
        np.stack((-sb, cb * sa, cb * ca), axis=-1),
    ), axis=-2)


def rotate(rpy: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R(rpy) v (..., 3) without forming R: the element-wise product, about 2x faster than
    ``rpy_to_matrix(rpy) @ v`` for many orientations and one vector (the lever arm of the sea states)."""
    rpy, v = np.asarray(rpy, dtype=float), np.asarray(v, dtype=float)
    ca, cb, cg = np.cos(rpy[..., 0]), np.cos(rpy[..., 1]), np.cos(rpy[..., 2])
    sa, sb, sg = np.sin(rpy[..., 0]), np.sin(rpy[..., 1]), np.sin(rpy[..., 2])
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    return np.stack((cg * cb * x + (cg * sb * sa - sg * ca) * y + (cg * sb * ca + sg * sa) * z,
                     sg * cb * x + (sg * sb * sa + cg * ca) * y + (sg * sb * ca - cg * sa) * z,
                     -sb * x + cb * sa * y + cb * ca * z), axis=-1)


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rpy_to_matrix`; pitch in [-pi/2, pi/2]."""
    R = np.asarray(R, dtype=float)
    pitch = np.arctan2(-R[..., 2, 0], np.hypot(R[..., 0, 0], R[..., 1, 0]))
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack((roll, pitch, yaw), axis=-1)


def rpy_to_quat(rpy: np.ndarray) -> np.ndarray:
    """Quaternion (x, y, z, w) of R = Rz Ry Rx."""
    rpy = np.asarray(rpy, dtype=float)
    ha, hb, hg = 0.5 * rpy[..., 0], 0.5 * rpy[..., 1], 0.5 * rpy[..., 2]
    ca, sa, cb, sb, cg, sg = np.cos(ha), np.sin(ha), np.cos(hb), np.sin(hb), np.cos(hg), np.sin(hg)
    return np.stack((
        sa * cb * cg - ca * sb * sg,
        ca * sb * cg + sa * cb * sg,
        ca * cb * sg - sa * sb * cg,
        ca * cb * cg + sa * sb * sg,
    ), axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (x, y, z, w); the quaternion is normalized first."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack((
        np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)), axis=-1),
        np.stack((2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)), axis=-1),
        np.stack((2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)), axis=-1),
    ), axis=-2)


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Quaternion (x, y, z, w), w >= 0, of a rotation matrix (Shepperd's method, branch per element)."""
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    cands = np.stack((
        np.stack((R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1], 1 + tr), -1),
        np.stack((1 + m00 - m11 - m22, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0],
                  R[..., 2, 1] - R[..., 1, 2]), -1),
        np.stack((R[..., 0, 1] + R[..., 1, 0], 1 - m00 + m11 - m22, R[..., 1, 2] + R[..., 2, 1],
                  R[..., 0, 2] - R[..., 2, 0]), -1),
        np.stack((R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 - m00 - m11 + m22,
                  R[..., 1, 0] - R[..., 0, 1]), -1),
    ), axis=-2)
    which = np.argmax(np.stack((tr, m00, m11, m22), axis=-1), axis=-1)
    q = np.take_along_axis(cands, which[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., 3:4] < 0, -q, q)


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw of a quaternion (x, y, z, w)."""
    return matrix_to_rpy(quat_to_matrix(q))


def rate_matrix(rpy: np.ndarray) -> np.ndarray:
    """E(rpy) with omega = E @ d(rpy)/dt for R = Rz Ry Rx (App. B, eq. B.16 for this sequence).

    omega = yaw_rate z + pitch_rate Rz y + roll_rate Rz Ry x.
    """
    rpy = np.asarray(rpy, dtype=float)
    cb, sb = np.cos(rpy[..., 1]), np.sin(rpy[..., 1])
    cg, sg = np.cos(rpy[..., 2]), np.sin(rpy[..., 2])
    z, o = np.zeros_like(cb), np.ones_like(cb)
    return np.stack((
        np.stack((cg * cb, -sg, z), axis=-1),
        np.stack((sg * cb, cg, z), axis=-1),
        np.stack((-sb, z, o), axis=-1),
    ), axis=-2)


def omega_from_rpy_rates(rpy: np.ndarray, rpy_rates: np.ndarray) -> np.ndarray:
    """Base-frame angular velocity from Euler-angle rates."""
    return np.einsum("...ij,...j->...i", rate_matrix(rpy), np.asarray(rpy_rates, dtype=float))


def rpy_rates_from_omega(rpy: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Euler-angle rates from the base-frame angular velocity (singular at pitch = +-90 deg)."""
    return np.linalg.solve(rate_matrix(rpy), np.asarray(omega, dtype=float)[..., None])[..., 0]


def omega_dot_from_rpy(rpy: np.ndarray, rpy_rates: np.ndarray, rpy_acc: np.ndarray) -> np.ndarray:
    """omega-dot = E(rpy) rpy_acc + dE/dt rpy_rates."""
    rpy = np.asarray(rpy, dtype=float)
    rd = np.asarray(rpy_rates, dtype=float)
    cb, sb = np.cos(rpy[..., 1]), np.sin(rpy[..., 1])
    cg, sg = np.cos(rpy[..., 2]), np.sin(rpy[..., 2])
    bd, gd = rd[..., 1], rd[..., 2]
    z = np.zeros_like(cb)
    Edot = np.stack((
        np.stack((-sg * gd * cb - cg * sb * bd, -cg * gd, z), axis=-1),
        np.stack((cg * gd * cb - sg * sb * bd, -sg * gd, z), axis=-1),
        np.stack((-cb * bd, z, z), axis=-1),
    ), axis=-2)
    return (np.einsum("...ij,...j->...i", rate_matrix(rpy), np.asarray(rpy_acc, dtype=float))
            + np.einsum("...ij,...j->...i", Edot, rd))


def rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation by |v| about v/|v|."""
    v = np.asarray(v, dtype=float)
    th = np.linalg.norm(v, axis=-1)[..., None, None]
    K = skew(v)
    small = th < 1e-8
    th_s = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th ** 2 / 6.0, np.sin(th_s) / th_s)
    b = np.where(small, 0.5 - th ** 2 / 24.0, (1.0 - np.cos(th_s)) / th_s ** 2)
    return np.eye(3) + a * K + b * (K @ K)


def matrix_to_rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation vector (axis * angle) of R, angle in [0, pi]."""
    q = matrix_to_quat(R)
    s = np.linalg.norm(q[..., :3], axis=-1)
    ang = 2.0 * np.arctan2(s, q[..., 3])
    scale = np.where(s < 1e-12, 2.0, ang / np.where(s < 1e-12, 1.0, s))
    return q[..., :3] * scale[..., None]
