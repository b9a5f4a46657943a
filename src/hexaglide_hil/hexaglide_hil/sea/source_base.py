"""The setpoint source interface: analytic platform motion about a base pose (plain numpy, no ROS).

A :class:`SetpointSource` turns a displacement ``d(t)`` in Euler coordinates (``_raw``, written by each source) into
``(pose, twist, accel)``, (..., 6) each, in ``hexaglide_base``: pose ``[x, y, z, roll, pitch, yaw]`` (R = Rz Ry Rx),
twist = TCP linear velocity + angular velocity omega (base frame), accel = linear acceleration + omega-dot:

    pose = base_pose + e(t) * d(t)   (translations; plus an optional rigid lever arm r: p = d_xyz + (R - I) r)

with a cosine ramp-in / ramp-out envelope ``e(t)`` (:func:`hexaglide_hil.sea.waves.cosine_ramp`), so motion starts
and ends at rest at the base pose. The sources: ``setpoint_sources.py`` (motion laws, and :func:`build_source` from a
sea-state spec), ``wave_source.py`` (waves through RAOs), ``csv_source.py`` (playback), ``identification_source.py``;
``feasibility.py`` checks a whole motion against the limits before it starts.
"""
from __future__ import annotations

import math

import numpy as np

from hexaglide_kinematics import rotations as rot

from .motion_laws import euler_to_twist_accel
from .waves import cosine_ramp_derivs

POSE_NAMES = ("x", "y", "z", "roll", "pitch", "yaw")

__all__ = ["SetpointSource", "POSE_NAMES"]


class SetpointSource:
    """Analytic motion about ``base_pose`` with a cosine ramp-in/out envelope (see module doc)."""

    kind = "base"

    def __init__(self, base_pose, duration: float | None, ramp_in: float = 0.0, ramp_out: float | None = None,
                 lever_arm=None, name: str = ""):
        self.base_pose = np.asarray(base_pose, dtype=float).reshape(6).copy()
        if duration is not None and not (duration > 0 and math.isfinite(duration)):
            duration = None
        self.duration = duration
        self.ramp_in = max(0.0, float(ramp_in))
        self.ramp_out = self.ramp_in if ramp_out is None else max(0.0, float(ramp_out))
        if self.duration is None:
            self.ramp_out = 0.0
        elif self.ramp_in + self.ramp_out > self.duration + 1e-12:
            raise ValueError(f"{name or self.kind}: ramp_time {self.ramp_in} s + ramp_out_time {self.ramp_out} s "
                             f"exceed the duration {self.duration} s")
        self.lever_arm = None if lever_arm is None or not np.any(lever_arm) else np.asarray(lever_arm, float).reshape(3)
        self.name = name or self.kind

    # --------------------------------------------------------------- to implement
    def _raw(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Displacement in Euler coordinates and its first/second time derivatives, (N, 6) each, t (N,)."""
        raise NotImplementedError

    def describe(self) -> str:
        return self.name

    # --------------------------------------------------------------- public
    @property
    def endless(self) -> bool:
        return self.duration is None

    def envelope(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, ad, add = cosine_ramp_derivs(t, self.ramp_in)
        if self.duration is None or self.ramp_out <= 0:
            return a, ad, add
        b, bd, bdd = cosine_ramp_derivs(self.duration - t, self.ramp_out)
        bd = -bd
        return a * b, ad * b + a * bd, add * b + 2 * ad * bd + a * bdd

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose, twist (v, omega), accel (a, omega-dot) at model-scale times t [s] (any shape) -> (..., 6)."""
        t = np.asarray(t, dtype=float)
        shape = t.shape
        tf = t.reshape(-1)
        end = self.duration if self.duration is not None else math.inf
        tc = np.clip(tf, 0.0, end)
        outside = (tf < 0.0) | (tf > end)
        q, qd, qdd = self._raw(tc)
        e, ed, edd = self.envelope(tc)
        e, ed, edd = e[:, None], ed[:, None], edd[:, None]
        d = e * q
        dd = ed * q + e * qd
        ddd = edd * q + 2 * ed * qd + e * qdd
        if self.lever_arm is not None:
            d, dd, ddd = self._apply_lever_arm(d, dd, ddd)
        pose = self.base_pose + d
        dd[outside] = 0.0
        ddd[outside] = 0.0
        twist, accel = euler_to_twist_accel(pose, dd, ddd)
        return pose.reshape(shape + (6,)), twist.reshape(shape + (6,)), accel.reshape(shape + (6,))

    def _apply_lever_arm(self, d, dd, ddd):
        """Move the displaced point by the rigid lever arm r: p = d_xyz + (R - I) r and its Euler-coord derivatives."""
        r = self.lever_arm
        zero = np.zeros_like(d)
        zero[:, 3:] = d[:, 3:]
        tw, ac = euler_to_twist_accel(zero, dd, ddd)        # omega, omega-dot of the displacement rotation
        w, wd = tw[:, 3:], ac[:, 3:]
        Rr = rot.rotate(d[:, 3:], r)
        wRr = rot.cross(w, Rr)
        out, outd, outdd = d.copy(), dd.copy(), ddd.copy()
        out[:, :3] += Rr - r
        outd[:, :3] += wRr
        outdd[:, :3] += rot.cross(wd, Rr) + rot.cross(w, wRr)
        return out, outd, outdd

    def check_times(self, dt: float, periods: int = 2) -> np.ndarray:
        """The dense sample used by :func:`check_feasibility`: the whole motion, or ramp + a few periods if endless."""
        if self.duration is not None:
            end = self.duration
        else:
            end = self.ramp_in + periods * self._period()
        n = int(math.ceil(end / dt)) + 1
        return np.linspace(0.0, end, max(n, 2))

    def _period(self) -> float:
        raise ValueError(f"{self.name}: endless motion needs a finite duration for its feasibility check")
