"""Shapes of the sea model's setpoint stream (no ROS): the TCP mapping of the floater (Froude scaling, App. B
rotations), the quintic Hermite the controller interpolates, the continuity blend's decaying quintic, the aero input's
Butterworth low-pass, and the safe stop's jerk-limited brake and ramp to the mean pose (docs/sea_model.md)."""
from __future__ import annotations

import math

import numpy as np

from hexaglide_kinematics import hermite5
from hexaglide_kinematics import rotations as rot

__all__ = ["floater_to_tcp", "smoothstep5", "butterworth2", "plan_brake", "stop_stream", "trajectory_at", "decay_quintic",
           "rpy_rates_to_twist", "twist_to_rpy_rates", "scalar_cosine_ramp", "LowPass2"]


def scalar_cosine_ramp(t: float, t_ramp: float) -> float:
    """Scalar cosine ramp, same as waves.cosine_ramp (fast path for the per-step code)."""
    if t >= t_ramp:
        return 1.0
    if t <= 0.0:
        return 0.0
    return 0.5 * (1.0 - math.cos(math.pi * t / t_ramp))


def butterworth2(fc: np.ndarray, fs: float) -> tuple[np.ndarray, ...]:
    """2nd-order Butterworth low-pass per channel (bilinear transform, prewarped): (b0, b1, b2, a1, a2), each like
    ``fc``; a channel with fc = 0 passes unfiltered (b0 = 1, the rest 0)."""
    fc = np.asarray(fc, dtype=float)
    on = fc > 0
    k = np.tan(math.pi * np.where(on, fc, 1.0) / fs)
    q = math.sqrt(2.0)
    norm = 1.0 / (1.0 + q * k + k * k)
    b0 = np.where(on, k * k * norm, 1.0)
    a1 = np.where(on, 2.0 * (k * k - 1.0) * norm, 0.0)
    a2 = np.where(on, (1.0 - q * k + k * k) * norm, 0.0)
    return b0, np.where(on, 2 * b0, 0.0), np.where(on, b0, 0.0), a1, a2


class LowPass2:
    """:func:`butterworth2` per channel in direct form I, started at steady state on its first sample (no start
    transient)."""

    def __init__(self, fc: np.ndarray, fs: float):
        self.coef = butterworth2(fc, fs)
        n = np.size(fc)
        self._x = np.zeros((2, n))    # past inputs
        self._y = np.zeros((2, n))    # past outputs
        self.started = False

    def __call__(self, u: np.ndarray) -> np.ndarray:
        if not self.started:
            self._x[:] = u
            self._y[:] = u
            self.started = True
        b0, b1, b2, a1, a2 = self.coef
        y = b0 * u + b1 * self._x[0] + b2 * self._x[1] - a1 * self._y[0] - a2 * self._y[1]
        self._x[1] = self._x[0]
        self._x[0] = u
        self._y[1] = self._y[0]
        self._y[0] = y
        return y


def smoothstep5(s):
    """Quintic 0 -> 1 on [0, 1] with zero slope and curvature at both ends, and its two derivatives."""
    s = np.clip(s, 0.0, 1.0)
    return (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5, 30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4,
            60 * s - 180 * s ** 2 + 120 * s ** 3)


def trajectory_at(t: np.ndarray, tp: np.ndarray, ps: np.ndarray, tw: np.ndarray, ac: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose, velocity and acceleration (K, 6) of a published trajectory (points at times ``tp`` with poses, twists,
    accels) at times ``t`` inside its span: the quintic Hermite between neighbouring points, as the controller
    samples it (rotations: omega and omega-dot taken as rpy rates, the differences involved are small)."""
    t = np.asarray(t, dtype=float)
    if len(tp) == 1:
        return (np.repeat(ps[:1], t.size, 0), np.repeat(tw[:1], t.size, 0), np.repeat(ac[:1], t.size, 0))
    i = np.clip(np.searchsorted(tp, t) - 1, 0, len(tp) - 2)
    h = (tp[i + 1] - tp[i])[:, None]
    coef = hermite5.coefficients(ps[i], tw[i], ac[i], ps[i + 1], tw[i + 1], ac[i + 1], h)
    return hermite5.evaluate(coef, (t - tp[i])[:, None] / h, h)


def decay_quintic(t: np.ndarray, e: np.ndarray, ev: np.ndarray, ea: np.ndarray, T: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic from value ``e``, rate ``ev``, acceleration ``ea`` (6,) at t = 0 to zero value, rate and acceleration
    at ``T`` (zero beyond): value, rate, acceleration (K, 6) at times ``t`` (K,)."""
    z = np.zeros_like(e)
    s = np.clip(np.asarray(t, dtype=float) / T, 0.0, 1.0)[:, None]
    return hermite5.evaluate(hermite5.coefficients(e, ev, ea, z, z, z, T), s, T)


def rpy_rates_to_twist(pose: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose with rpy rates / accelerations (K, 6) -> pose, twist (v, omega), accel (a, omega-dot) (App. B)."""
    twist, acc = qd.copy(), qdd.copy()
    twist[:, 3:6] = rot.omega_from_rpy_rates(pose[:, 3:6], qd[:, 3:6])
    acc[:, 3:6] = rot.omega_dot_from_rpy(pose[:, 3:6], qd[:, 3:6], qdd[:, 3:6])
    return pose, twist, acc


def twist_to_rpy_rates(pose: np.ndarray, twist: np.ndarray, acc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`rpy_rates_to_twist`: omega-dot = E(rpy) rpy'' + E'(rpy, rpy') rpy' solved for rpy''."""
    rpy = pose[:, 3:6]
    rd = rot.rpy_rates_from_omega(rpy, twist[:, 3:6])
    rest = acc[:, 3:6] - rot.omega_dot_from_rpy(rpy, rd, np.zeros_like(rd))
    qd = np.concatenate([twist[:, 0:3], rd], axis=1)
    qdd = np.concatenate([acc[:, 0:3], np.linalg.solve(rot.rate_matrix(rpy), rest[..., None])[..., 0]], axis=1)
    return pose.copy(), qd, qdd


def floater_to_tcp(x: np.ndarray, v: np.ndarray, a: np.ndarray, scale: float, mean_pose: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full-scale floater motion (..., 6) -> model-scale TCP pose, twist (v, omega), accel (a, omega-dot)."""
    sq = math.sqrt(scale)
    pose = np.empty_like(x)
    twist = np.empty_like(v)
    acc = np.empty_like(a)
    pose[..., 0:3] = mean_pose[0:3] + x[..., 0:3] / scale
    rpy = mean_pose[3:6] + x[..., 3:6]
    pose[..., 3:6] = rpy
    rpy_d = v[..., 3:6] * sq
    rpy_dd = a[..., 3:6] * scale
    twist[..., 0:3] = v[..., 0:3] / sq
    twist[..., 3:6] = rot.omega_from_rpy_rates(rpy, rpy_d)
    acc[..., 0:3] = a[..., 0:3]
    acc[..., 3:6] = rot.omega_dot_from_rpy(rpy, rpy_d, rpy_dd)
    return pose, twist, acc


def plan_brake(c, p0: np.ndarray, v0: np.ndarray, a0: np.ndarray) -> tuple:
    """Quintic per DoF from (p0, v0, a0) to rest at p1 = p0 + v0 T / 2 + a0 T^2 / 12 (the end the motion
    reaches without reversing). T: the shortest of safe_stop_brake x 1.25^k (at most 4 x safe_stop_brake) whose
    jerk stays within stop_jerk and acceleration within stop_accel; the one with the least excess otherwise
    (a stop is never stretched into a long excursion). The start acceleration is limited to stop_accel (a
    diverging model's), p1 kept inside the clamp box. Twist/accel are taken as the pose's derivatives (small
    angles). ``c``: the SeaModelConfig (limits.*). Returns (T, p0, v0, a0, c3, c4, c5, p1)."""
    jlim = np.array([c.stop_jerk[0]] * 3 + [c.stop_jerk[1]] * 3)
    alim = np.array([c.stop_accel[0]] * 3 + [c.stop_accel[1]] * 3)
    v0 = np.where(np.isfinite(v0), v0, 0.0)
    a0 = np.clip(np.where(np.isfinite(a0), a0, 0.0), -alim, alim)
    lo, hi = c.mean_pose - c.max_offset, c.mean_pose + c.max_offset
    best = None
    tb = c.safe_stop_brake
    s01 = np.linspace(0.0, 1.0, 41)[:, None]
    while tb <= 4.0 * c.safe_stop_brake * (1 + 1e-9):
        p1 = np.clip(p0 + v0 * tb / 2 + a0 * tb * tb / 12, np.minimum(lo, p0), np.maximum(hi, p0))
        d = p1 - p0
        c3 = (20 * d - 12 * v0 * tb - 3 * a0 * tb ** 2) / (2 * tb ** 3)
        c4 = (-30 * d + 16 * v0 * tb + 3 * a0 * tb ** 2) / (2 * tb ** 4)
        c5 = (12 * d - 6 * v0 * tb - a0 * tb ** 2) / (2 * tb ** 5)
        t = s01 * tb
        jerk = 6 * c3 + 24 * c4 * t + 60 * c5 * t * t
        acc = a0 + 6 * c3 * t + 12 * c4 * t ** 2 + 20 * c5 * t ** 3
        excess = max(float(np.max(np.abs(jerk) / jlim)), float(np.max(np.abs(acc) / alim)))
        cand = (tb, p0.copy(), v0.copy(), a0.copy(), c3, c4, c5, p1)
        if best is None or excess < best[0]:
            best = (excess, cand)
        if excess <= 1.0 + 1e-9:
            return cand
        tb *= 1.25
    return best[1]


def stop_stream(c, brake: tuple | None, stop_pose: np.ndarray, tau: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """The safe-stop stream at times ``tau`` after the stop (SeaModelConfig ``c``): the jerk-limited ``brake``
    (:func:`plan_brake`), a hold of ``safe_stop_hold``, then a quintic ramp from ``stop_pose`` to the mean pose over
    ``safe_stop_time``. Returns (poses, twists, accels, finished)."""
    tau = np.asarray(tau, dtype=float)
    tb = 0.0
    poses = np.empty((tau.size, 6))
    twists = np.zeros((tau.size, 6))
    accels = np.zeros((tau.size, 6))
    if brake is not None:
        tb, p0, v0, a0, c3, c4, c5, _ = brake
        b = tau < tb
        if np.any(b):
            t = np.clip(tau[b], 0.0, None)[:, None]
            poses[b] = p0 + v0 * t + a0 * t ** 2 / 2 + c3 * t ** 3 + c4 * t ** 4 + c5 * t ** 5
            twists[b] = v0 + a0 * t + 3 * c3 * t ** 2 + 4 * c4 * t ** 3 + 5 * c5 * t ** 4
            accels[b] = a0 + 6 * c3 * t + 12 * c4 * t ** 2 + 20 * c5 * t ** 3
    r = tau >= tb
    if np.any(r):
        s, sd, sdd = smoothstep5((tau[r] - tb - c.safe_stop_hold) / c.safe_stop_time)
        d = c.mean_pose - stop_pose
        poses[r] = stop_pose + np.outer(s, d)
        twists[r] = np.outer(sd / c.safe_stop_time, d)
        accels[r] = np.outer(sdd / c.safe_stop_time ** 2, d)
    return poses, twists, accels, bool(np.all(tau >= tb + c.safe_stop_hold + c.safe_stop_time))
