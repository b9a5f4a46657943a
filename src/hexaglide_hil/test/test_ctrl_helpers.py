"""Shared helpers (no tests) of the controller unit tests: simulated clock, drive feedback, motion-law setpoints."""
from __future__ import annotations


import numpy as np

from hexaglide_drivers.cycle import CycleFeedback

from hexaglide_hil.control.supervisor import BASE_FRAME, Setpoint
from hexaglide_hil.sea.motion_laws import thesis_law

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
    """Thesis motion law 1 (Table 2-3) with x amplitude ``amp``: pose, twist, acceleration (K, 6)."""
    return thesis_law("law1", robot.home_pose, amplitude=amp).sample(np.atleast_1d(np.asarray(t, dtype=float)))


def law_setpoint(robot, now, t0, n=5, step=0.01, amp=0.5, frame=BASE_FRAME):
    tt = now + np.arange(n) * step
    p, tw, ac = law1(robot, tt - t0, amp)
    return Setpoint(now, frame, tt, p, tw, ac, now)
