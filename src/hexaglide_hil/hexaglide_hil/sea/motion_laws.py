"""The thesis' prescribed TCP motion laws as analytic, vectorized time functions (plain numpy, no ROS).

* Table 2-3 (inverse-kinematics validation, f = 0.7 Hz):
  law 1: x = 0.5 sin(2 pi f t), z = z_TCP, all else 0.
  law 2: y = 0.3 sin(2 pi f t), gamma (yaw) = 15 deg sin(2 pi f t), z = z_TCP.
  READING: the table's gamma column for law 2 holds only "15" while the other moving coordinate is written as a
  sinusoid; a constant 15 deg yaw would not be a "motion law", so it is read as a 15 deg *amplitude* sinusoid in
  phase with y. ``law2_constant_yaw`` gives the other reading (y sinusoid at a fixed 15 deg yaw).
* Table 4-1 / eq. 4.1 (Chapter-4 design study): six single-coordinate sinusoids ``q = A0 + A sin(2 pi f t)`` about
  an offset pose A0 (default the home pose): x 0.5 m, y 0.3 m (= L_Wsd,y / 2), z 0.25 m (= L_Wsd,z / 2),
  alpha/beta/gamma 15 deg, f = 0.7 Hz. Names ``mov_x, mov_y, mov_z, mov_alpha, mov_beta, mov_gamma`` (aliases
  ``x, y, z, roll, pitch, yaw``), matching ``hexaglide_kinematics.study_laws``.

A pose is ``[x, y, z, roll, pitch, yaw]`` with R = Rz(yaw) Ry(pitch) Rx(roll). :meth:`SinusoidalMotion.sample`
returns the pose, the twist (TCP linear velocity and base-frame angular velocity omega — NOT Euler-angle rates) and
the acceleration (linear acceleration and omega-dot): omega = E(rpy) rpy_dot, omega_dot = E rpy_ddot + E_dot rpy_dot
(App. B, eq. B.14-B.16 for this rotation sequence; checked against :mod:`hexaglide_kinematics.rotations`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["euler_to_twist_accel", "SinusoidalMotion", "thesis_law", "LAW_NAMES", "TABLE_4_1_AMPLITUDES"]

DEG = math.pi / 180.0
#: Table 4-1 default amplitudes per coordinate [m, m, m, rad, rad, rad].
TABLE_4_1_AMPLITUDES = (0.5, 0.3, 0.25, 15 * DEG, 15 * DEG, 15 * DEG)
_T41 = {"mov_x": 0, "mov_y": 1, "mov_z": 2, "mov_alpha": 3, "mov_beta": 4, "mov_gamma": 5}
_ALIASES = {"x": "mov_x", "y": "mov_y", "z": "mov_z", "alpha": "mov_alpha", "roll": "mov_alpha",
            "beta": "mov_beta", "pitch": "mov_beta", "gamma": "mov_gamma", "yaw": "mov_gamma",
            "mov_roll": "mov_alpha", "mov_pitch": "mov_beta", "mov_yaw": "mov_gamma",
            "1": "law1", "2": "law2", "law_1": "law1", "law_2": "law2"}
LAW_NAMES = ("law1", "law2", "law2_constant_yaw") + tuple(_T41)


def _omega_and_dot(rpy: np.ndarray, rd: np.ndarray, rdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """omega = E(rpy) rpy_dot and omega_dot = E rpy_ddot + E_dot rpy_dot for R = Rz Ry Rx, written out element-wise
    (App. B, eq. B.16 for this sequence; E = [[cg cb, -sg, 0], [sg cb, cg, 0], [-sb, 0, 1]]). Same result as
    ``rotations.omega_from_rpy_rates`` / ``omega_dot_from_rpy`` (tested), without their per-call overhead."""
    cb, sb = np.cos(rpy[..., 1]), np.sin(rpy[..., 1])
    cg, sg = np.cos(rpy[..., 2]), np.sin(rpy[..., 2])
    ad, bd, gd = rd[..., 0], rd[..., 1], rd[..., 2]
    add, bdd, gdd = rdd[..., 0], rdd[..., 1], rdd[..., 2]
    w = np.empty(np.broadcast_shapes(rpy.shape, rd.shape))
    wd = np.empty_like(w)
    w[..., 0] = cg * cb * ad - sg * bd
    w[..., 1] = sg * cb * ad + cg * bd
    w[..., 2] = -sb * ad + gd
    wd[..., 0] = cg * cb * add - sg * bdd + (-sg * gd * cb - cg * sb * bd) * ad - cg * gd * bd
    wd[..., 1] = sg * cb * add + cg * bdd + (cg * gd * cb - sg * sb * bd) * ad - sg * gd * bd
    wd[..., 2] = -sb * add + gdd - cb * bd * ad
    return w, wd


def euler_to_twist_accel(pose, pose_d, pose_dd) -> tuple[np.ndarray, np.ndarray]:
    """Twist (v, omega) and acceleration (a, omega_dot) from the pose and its Euler-coordinate derivatives (..., 6)."""
    pose = np.asarray(pose, dtype=float)
    pose_d = np.asarray(pose_d, dtype=float)
    pose_dd = np.asarray(pose_dd, dtype=float)
    twist = np.empty(np.broadcast_shapes(pose.shape, pose_d.shape))
    accel = np.empty_like(twist)
    twist[..., :3] = pose_d[..., :3]
    accel[..., :3] = pose_dd[..., :3]
    twist[..., 3:], accel[..., 3:] = _omega_and_dot(pose[..., 3:], pose_d[..., 3:], pose_dd[..., 3:])
    return twist, accel


@dataclass(frozen=True)
class SinusoidalMotion:
    """q_j(t) = center_j + amplitude_j sin(2 pi f_j t + phase_j) for each pose coordinate j (eq. 4.1)."""

    center: np.ndarray      # (6,) absolute pose about which the motion oscillates (A0)
    amplitude: np.ndarray   # (6,) [m, rad]
    frequency: np.ndarray   # (6,) [Hz]
    phase: np.ndarray       # (6,) [rad]
    name: str = "sinusoid"

    @staticmethod
    def make(center, amplitude, frequency, phase=0.0, name: str = "sinusoid") -> "SinusoidalMotion":
        arr = [np.broadcast_to(np.asarray(v, dtype=float), (6,)).copy() for v in (center, amplitude, frequency, phase)]
        for label, a in zip(("center", "amplitude", "frequency", "phase"), arr):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name}: {label}: expected 6 finite numbers, got {a.tolist()}")
        if np.any(arr[2] < 0):
            raise ValueError(f"{name}: frequency: expected >= 0 Hz, got {arr[2].tolist()}")
        return SinusoidalMotion(*arr, name=name)

    @property
    def period(self) -> float:
        """Common period [s] (inf when nothing moves; the slowest moving coordinate otherwise)."""
        f = self.frequency[(self.amplitude != 0) & (self.frequency > 0)]
        return float(1.0 / f.min()) if f.size else math.inf

    def euler(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose and its Euler-coordinate first and second time derivatives, (..., 6) each, for t (...)."""
        t = np.asarray(t, dtype=float)[..., None]
        w = 2.0 * math.pi * self.frequency
        arg = w * t + self.phase
        s, c = np.sin(arg), np.cos(arg)
        q = self.center + self.amplitude * s
        qd = self.amplitude * w * c
        qdd = -self.amplitude * w * w * s
        return q, qd, qdd

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, twist (v, omega) and acceleration (a, omega_dot), (..., 6) each."""
        q, qd, qdd = self.euler(t)
        tw, ac = euler_to_twist_accel(q, qd, qdd)
        return q, tw, ac


def _canonical(name: str) -> str:
    key = str(name).strip().lower().replace(".", "").replace(" ", "_")
    key = _ALIASES.get(key, key)
    if key not in LAW_NAMES:
        raise ValueError(f"motion law {name!r}: expected one of {list(LAW_NAMES)} "
                         f"(aliases x, y, z, roll/alpha, pitch/beta, yaw/gamma, 1, 2)")
    return key


def thesis_law(name: str, home_pose, offset=None, amplitude: float | None = None,
               frequency: float = 0.7) -> SinusoidalMotion:
    """A thesis motion law about ``home_pose + offset`` (offset default 0).

    ``name``: ``law1``, ``law2`` (Table 2-3), ``law2_constant_yaw`` (the other reading of Table 2-3), or a
    Table 4-1 law ``mov_x`` ... ``mov_gamma``. ``amplitude`` [m or rad] overrides the moving coordinate's amplitude
    (for law 2: the y amplitude; the yaw amplitude stays 15 deg). ``frequency`` [Hz], default 0.7 (thesis).
    """
    key = _canonical(name)
    home = np.asarray(home_pose, dtype=float).reshape(6)
    off = np.zeros(6) if offset is None else np.asarray(offset, dtype=float).reshape(6)
    center = home + off
    amp = np.zeros(6)
    if key == "law1":
        amp[0] = 0.5 if amplitude is None else amplitude
    elif key == "law2":
        amp[1] = 0.3 if amplitude is None else amplitude
        amp[5] = 15 * DEG
    elif key == "law2_constant_yaw":
        amp[1] = 0.3 if amplitude is None else amplitude
        center = center.copy()
        center[5] += 15 * DEG
    else:
        j = _T41[key]
        amp[j] = TABLE_4_1_AMPLITUDES[j] if amplitude is None else amplitude
    return SinusoidalMotion.make(center, amp, frequency, 0.0, name=key)
