"""The identification regressor: the full model's slider forces and the balance wrench, linear in the parameters.

A rigid body's required wrench about a reference point O (here the TCP) is linear in its 10 inertial parameters
(thesis eq. 3.10-3.15 written about O instead of the COM G):

    pi_p = [m, m c_x, m c_y, m c_z, I_xx, I_xy, I_xz, I_yy, I_yz, I_zz]

with c the COM from the TCP and I the inertia tensor *about the TCP* (I_O = I_G + m (|c|^2 1 - c c^T), parallel
axes), both in the platform frame. In platform axes, with a' = R^T (a - g), w' = R^T w, w-dot' = R^T w-dot:

    F' = m a' + (w-dot' x) h + (w' x)(w' x) h                    h = m c
    M' = I_O w-dot' + w' x (I_O w') + h x a'                     (about the TCP)

and the base-frame wrench is (R F', R M'). The legs carry that wrench to the sliders through the transposed
Jacobian, tau = J^T W (eq. 3.29; J^-T = [n_i; b_i x n_i] / (n_i . u_i), eq. 2.15-2.17), so the full model's
inverse dynamics (docs/physics.md) splits exactly into the mechanism without the payload and the payload's share:

    tau = tau_known(q, q-dot, q-ddot) + J^T Y_w(q, q-dot, q-ddot) pi_p

The drives add per slider (measured motor force = rail force + what the motor side needs): the reflected rotor
and pulley inertia m_a lambda-ddot (the armature), viscous friction c_v lambda-dot and Coulomb friction
F_c sign(lambda-dot):

    pi = [pi_p (10) | m_a (6) | c_v (6) | F_c (6)],      F_motor = tau_known + Y pi

The balance between platform and payload measures the aerodynamic wrench minus the payload's required wrench
(``robot.balance_wrench``), so balance = aero - Y_w pi_p (base frame) or - Y' pi_p (platform frame, about the TCP):
the same pi_p, and no drive parameters.
"""
from __future__ import annotations

import numpy as np

from .. import rotations as rot

N_PAYLOAD = 10
N_DRIVE = 18                      # armature, viscous, Coulomb for each of the six sliders
N_PARAMS = N_PAYLOAD + N_DRIVE
PAYLOAD_NAMES = ("m", "m*cx", "m*cy", "m*cz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")
DRIVE_KINDS = ("armature", "viscous", "coulomb")


def param_names() -> list[str]:
    """Names of the entries of pi, in order (payload about the TCP, then the drives per slider)."""
    return list(PAYLOAD_NAMES) + [f"{k}_{i + 1}" for k in DRIVE_KINDS for i in range(6)]


def pi_from_body(mass: float, com: np.ndarray, inertia_com: np.ndarray) -> np.ndarray:
    """The 10 inertial parameters (TCP reference, platform frame) of a body: mass, COM, inertia about its COM."""
    c = np.asarray(com, dtype=float)
    i_o = np.asarray(inertia_com, dtype=float) + mass * (c @ c * np.eye(3) - np.outer(c, c))
    return np.array([mass, *(mass * c), i_o[0, 0], i_o[0, 1], i_o[0, 2], i_o[1, 1], i_o[1, 2], i_o[2, 2]])


def payload_from_pi(pi: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, COM (3,), inertia about the COM (3, 3)) of the first 10 entries of pi (mass must be nonzero)."""
    p = np.asarray(pi, dtype=float)
    m = float(p[0])
    c = p[1:4] / m
    i_o = np.array([[p[4], p[5], p[6]], [p[5], p[7], p[8]], [p[6], p[8], p[9]]])
    return m, c, i_o - m * (c @ c * np.eye(3) - np.outer(c, c))


def _inertia_map(v: np.ndarray) -> np.ndarray:
    """L(v) (..., 3, 6) with I v = L(v) [Ixx, Ixy, Ixz, Iyy, Iyz, Izz] for a symmetric I."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = np.zeros_like(x)
    return np.stack((np.stack((x, y, z, o, o, o), -1),
                     np.stack((o, x, o, y, z, o), -1),
                     np.stack((o, o, x, o, y, z), -1)), -2)


def wrench_regressor(pose: np.ndarray, twist: np.ndarray, accel: np.ndarray, gravity: np.ndarray,
                     frame: str = "base") -> np.ndarray:
    """Y_w (..., 6, 10): the required wrench (force, moment about the TCP) of a rigid body on the platform,
    W = Y_w pi_p (module docstring; eq. 3.10-3.15 about the TCP), in the "base" or "platform" frame."""
    pose, twist, accel = (np.asarray(a, dtype=float) for a in (pose, twist, accel))
    R = rot.rpy_to_matrix(pose[..., 3:6])
    Rt = np.swapaxes(R, -1, -2)
    a = np.einsum("...ij,...j->...i", Rt, accel[..., 0:3] - np.asarray(gravity, dtype=float))
    w = np.einsum("...ij,...j->...i", Rt, twist[..., 3:6])
    dw = np.einsum("...ij,...j->...i", Rt, accel[..., 3:6])
    sw = rot.skew(w)
    Y = np.zeros(pose.shape[:-1] + (6, N_PAYLOAD))
    Y[..., 0:3, 0] = a
    Y[..., 0:3, 1:4] = rot.skew(dw) + sw @ sw
    Y[..., 3:6, 1:4] = -rot.skew(a)
    Y[..., 3:6, 4:10] = _inertia_map(dw) + sw @ _inertia_map(w)
    if frame == "platform":
        return Y
    if frame != "base":
        raise ValueError(f"frame: expected 'base' or 'platform', got {frame!r}")
    out = np.empty_like(Y)
    out[..., 0:3, :] = R @ Y[..., 0:3, :]
    out[..., 3:6, :] = R @ Y[..., 3:6, :]
    return out


def drive_regressor(lamd: np.ndarray, lamdd: np.ndarray, coulomb_velocity: float = 0.0) -> np.ndarray:
    """(..., 6, 18): per slider lambda-ddot (armature), lambda-dot (viscous), sign(lambda-dot) (Coulomb;
    tanh(lambda-dot / coulomb_velocity) when that is > 0) on the slider's own row."""
    lamd, lamdd = np.asarray(lamd, dtype=float), np.asarray(lamdd, dtype=float)
    sgn = np.tanh(lamd / coulomb_velocity) if coulomb_velocity > 0 else np.sign(lamd)
    Y = np.zeros(lamd.shape[:-1] + (6, N_DRIVE))
    idx = np.arange(6)
    for k, col in enumerate((lamdd, lamd, sgn)):
        Y[..., idx, 6 * k + idx] = col
    return Y


class Regressor:
    """tau = tau_known + Y pi and balance = aero + Y_b pi for a robot model (its payload is what pi replaces)."""

    def __init__(self, robot):
        self.robot = robot
        self.known = robot.without_payload()
        self.gravity = np.asarray(robot.gravity, dtype=float)

    def known_forces(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """tau_known (..., 6) [N]: full-model inverse dynamics of the mechanism without the payload."""
        return np.asarray(self.known.inverse_dynamics(pose, twist, accel, model="full"), dtype=float)

    def payload_forces(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """J^T Y_w (..., 6, 10): the slider forces per payload parameter (eq. 3.29 for the payload's wrench)."""
        yw = wrench_regressor(pose, twist, accel, self.gravity)
        jinv_t = np.swapaxes(np.asarray(self.known.jacobian_inv(pose), dtype=float), -1, -2)
        return np.linalg.solve(jinv_t, yw)

    def forces(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray, lamd: np.ndarray | None = None,
               lamdd: np.ndarray | None = None, coulomb_velocity: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(tau_known (..., 6), Y (..., 6, 28)); lamd / lamdd default to the IK rates of the platform state."""
        if lamd is None or lamdd is None:
            _, lamd_ik, lamdd_ik = self.known.slider_state(pose, twist, accel)
            lamd = lamd_ik if lamd is None else lamd
            lamdd = lamdd_ik if lamdd is None else lamdd
        yp = self.payload_forces(pose, twist, accel)
        yd = drive_regressor(lamd, lamdd, coulomb_velocity)
        return self.known_forces(pose, twist, accel), np.concatenate([yp, yd], axis=-1)

    def balance(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray, frame: str = "platform") -> np.ndarray:
        """Y_b (..., 6, 28): balance wrench = aero + Y_b pi (only the payload columns are nonzero)."""
        yw = -wrench_regressor(pose, twist, accel, self.gravity, frame)
        return np.concatenate([yw, np.zeros(yw.shape[:-1] + (N_DRIVE,))], axis=-1)

    def payload_pi(self) -> np.ndarray:
        """pi_p of the robot config's payload (config/hexaglide.yaml masses.payload)."""
        p = self.robot.payload
        return pi_from_body(float(p.mass), p.com, p.inertia)
