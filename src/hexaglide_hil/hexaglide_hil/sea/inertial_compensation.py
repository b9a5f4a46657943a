"""Inertial compensation of the balance wrench (no ROS).

The 6-axis balance between platform (TCP) and payload measures the aerodynamic load *and* the inertial and weight
wrench of the model above it. The physics core gives that second part for a platform state,
``robot.balance_wrench(pose, twist, accel)`` (= - payload inertial and weight wrench, about the TCP, base frame;
docs/CONTRACTS.md), so

    aero = measured - robot.balance_wrench(pose_c, twist_c, accel_c)

with the *commanded* platform state at the wrench sample's time (the controller's /hexaglide/platform/command, or,
when that is missing, the sea model's own setpoint history shifted by the measured loop delay).
"""
from __future__ import annotations

from collections import deque
from typing import Callable

import numpy as np

__all__ = ["StateHistory", "InertialCompensator", "payload_mass_matrix", "inertial_loop_gain"]


class StateHistory:
    """Time-stamped platform states (pose, twist, accel), linearly interpolated at a query time."""

    def __init__(self, span: float = 2.0):
        self.span = span
        self._t: deque = deque()
        self._s: deque = deque()

    def __len__(self) -> int:
        return len(self._t)

    def clear(self) -> None:
        self._t.clear()
        self._s.clear()

    def add(self, t: float, pose, twist, accel) -> None:
        if self._t and t <= self._t[-1]:
            if t == self._t[-1]:
                self._s[-1] = np.concatenate([pose, twist, accel]).astype(float)
            return  # time going backwards: ignored
        self._t.append(float(t))
        self._s.append(np.concatenate([pose, twist, accel]).astype(float))
        while self._t and self._t[0] < t - self.span:
            self._t.popleft()
            self._s.popleft()

    @property
    def latest_time(self) -> float | None:
        return self._t[-1] if self._t else None

    def at(self, t: float, tolerance: float = 0.05) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(pose, twist, accel) at ``t``; None if ``t`` lies more than ``tolerance`` outside the stored span."""
        if not self._t or t < self._t[0] - tolerance or t > self._t[-1] + tolerance:
            return None
        ts = np.fromiter(self._t, float, len(self._t))
        i = int(np.searchsorted(ts, t))
        if i <= 0:
            s = self._s[0]
        elif i >= len(ts):
            s = self._s[-1]
        else:
            w = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
            s = self._s[i - 1] * (1 - w) + self._s[i] * w
        return s[0:6].copy(), s[6:12].copy(), s[12:18].copy()


class InertialCompensator:
    """Removes the payload's inertial and weight wrench from balance samples."""

    def __init__(self, payload_wrench: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]):
        """``payload_wrench(pose, twist, accel)`` is ``robot.balance_wrench`` of the physics core."""
        self.payload_wrench = payload_wrench

    @classmethod
    def from_robot(cls, robot) -> "InertialCompensator":
        return cls(lambda p, tw, a: robot.balance_wrench(p, tw, a))

    def inertial(self, pose, twist, accel) -> np.ndarray:
        return np.asarray(self.payload_wrench(np.asarray(pose, float), np.asarray(twist, float),
                                              np.asarray(accel, float)), dtype=float)

    def compensate(self, measured, pose, twist, accel) -> np.ndarray:
        """Aerodynamic wrench = measured balance wrench - inertial/weight wrench at the given platform state."""
        return np.asarray(measured, dtype=float) - self.inertial(pose, twist, accel)


def payload_mass_matrix(payload_wrench: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
                        pose: np.ndarray) -> np.ndarray:
    """6x6 generalized mass of the payload about the TCP (base frame): ``-d balance_wrench / d accel`` at ``pose``."""
    pose = np.asarray(pose, dtype=float)
    z = np.zeros(6)
    w0 = np.asarray(payload_wrench(pose, z, z), dtype=float)
    m = np.empty((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1.0
        m[:, j] = -(np.asarray(payload_wrench(pose, z, e), dtype=float) - w0)
    return m


def inertial_loop_gain(payload_mass: np.ndarray, floater_inertia: np.ndarray, scale: float) -> float:
    """Gain of the algebraic loop force -> model acceleration -> setpoint acceleration -> balance inertia.

    A relative compensation error e of the payload's inertial wrench re-enters the model as
    ``e (M + A)^-1 M_payload`` (full scale); this returns the spectral radius of ``(M + A)^-1 M_payload,full``
    (Froude: mass n^3, first moment n^4, inertia n^5). Above ~1 the loop is only stable because the compensation is
    accurate and the aero input is low-pass filtered.
    """
    n = float(scale)
    mp = np.array(payload_mass, dtype=float)
    mp[:3, :3] *= n ** 3
    mp[:3, 3:] *= n ** 4
    mp[3:, :3] *= n ** 4
    mp[3:, 3:] *= n ** 5
    return float(np.max(np.abs(np.linalg.eigvals(np.linalg.solve(floater_inertia, mp)))))
