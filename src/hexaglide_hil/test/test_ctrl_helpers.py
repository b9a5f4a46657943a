"""Shared helpers (no tests) of the controller unit tests: simulated clock, drive feedback, motion-law setpoints."""
from __future__ import annotations


import numpy as np

from hexaglide_drivers.cycle import CycleFeedback

from hexaglide_hil.control.supervisor import BASE_FRAME, Setpoint

DT = 0.004
W = 2 * np.pi * 0.7


class Clock:
    def __init__(self, t0: float = 1000.0):
        self.t = t0

    def __call__(self) -> float:
        return self.t


def feedback(lam, homed=True, enabled=True, faults=()):
    lam = np.asarray(lam, dtype=float)
    return CycleFeedback.simulated(lam, homed=homed, enabled=enabled, faults=faults)


def law1(robot, t, amp=0.5):
    """Thesis motion law 1: x = amp sin(2 pi 0.7 t) (Table 2-3), pose/twist/accel (K, 6)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    p = np.tile(robot.home_pose, (t.shape[0], 1))
    tw = np.zeros_like(p)
    ac = np.zeros_like(p)
    p[:, 0] = amp * np.sin(W * t)
    tw[:, 0] = amp * W * np.cos(W * t)
    ac[:, 0] = -amp * W * W * np.sin(W * t)
    return p, tw, ac


def law_setpoint(robot, now, t0, n=5, step=0.01, amp=0.5, frame=BASE_FRAME):
    tt = now + np.arange(n) * step
    p, tw, ac = law1(robot, tt - t0, amp)
    return Setpoint(now, frame, tt, p, tw, ac, now)
