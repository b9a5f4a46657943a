"""Servo reference of the six mock axes: the interpolator between SYNC set-points and the stop ramps.

CSP and IP alike interpolate linearly over one interpolation period from where the reference is at the SYNC to the
new target (a late SYNC leaves the reference holding at the last target). The drive's own velocity feed-forward
(``mock.servo.velocity_feedforward``, 0 by default: the master sends it in 0x60B1) is the segment's slope. A stop
replaces the segment: a ramp with a deceleration (slow down 0x6084, quick stop 0x6085) from the reference position
and velocity at that instant, or a hold where it stands (current / voltage limit, disable: the servo loops stop the
axis as hard as their force limit allows). Units: metres on the motor side of the belt, seconds of plant time.
"""
from __future__ import annotations

import math

import numpy as np

from .. import cia402 as ds

RAMP_KINDS = (ds.STOP_SLOW_DOWN, ds.STOP_QUICK)


class Interpolator:
    """Reference position and velocity feed-forward of ``n`` axes (arrays of shape (n,))."""

    def __init__(self, x0: np.ndarray, period: float, vff: np.ndarray):
        n = len(x0)
        self.a = np.array(x0, dtype=float)       # segment start / end [m]
        self.b = np.array(x0, dtype=float)
        self.t0 = 0.0                            # plant time of the segment start
        self.period = np.full(n, float(period))  # interpolation period per axis [s]
        self.vff = np.asarray(vff, dtype=float)
        self.stopping = np.zeros(n, dtype=bool)  # a stop replaces the segment
        self.stop_x = np.zeros(n)
        self.stop_v = np.zeros(n)
        self.stop_t = np.zeros(n)
        self.stop_dec = np.full(n, np.inf)        # [m/s^2]; inf = hold where it stands

    # ------------------------------------------------------------------ evaluation
    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reference position and internal velocity feed-forward, shape (len(t), n), at plant times ``t``."""
        frac = np.clip((t[:, None] - self.t0) / self.period, 0.0, 1.0)
        slope = (self.b - self.a) / self.period
        x = self.a + frac * (self.b - self.a)
        v = np.where(frac < 1.0, slope, 0.0) * self.vff
        for k in np.flatnonzero(self.stopping):
            v0, dec = self.stop_v[k], self.stop_dec[k]
            tau = np.clip(t - self.stop_t[k], 0.0, abs(v0) / dec if math.isfinite(dec) else 0.0)
            x[:, k] = self.stop_x[k] + v0 * tau - 0.5 * math.copysign(dec if math.isfinite(dec) else 0.0, v0) * tau ** 2
            v[:, k] = 0.0
        return x, v

    def position(self, t: float) -> np.ndarray:
        return self.at(np.array([t]))[0][0]

    def slope(self, k: int, t: float) -> float:
        """Reference velocity of axis ``k`` at ``t`` [m/s] (the segment's, or the ramp's while stopping)."""
        if self.stopping[k]:
            dec, v0 = self.stop_dec[k], self.stop_v[k]
            if not math.isfinite(dec):
                return 0.0
            tau = max(0.0, t - self.stop_t[k])
            return math.copysign(max(0.0, abs(v0) - dec * tau), v0)
        if (t - self.t0) >= self.period[k]:
            return 0.0
        return float((self.b[k] - self.a[k]) / self.period[k])

    # ------------------------------------------------------------------ commands
    def new_segment(self, t: float, targets: np.ndarray, periods: np.ndarray) -> None:
        """Start the segments at ``t`` towards ``targets`` [m] (NaN: hold where the reference is)."""
        xa = self.position(t)
        moving = ~self.stopping
        self.t0 = t
        self.period[:] = periods
        self.a = np.where(moving, xa, self.a)
        self.b = np.where(moving & ~np.isnan(targets), targets, np.where(moving, xa, self.b))
        # a stopping axis keeps its ramp; its segment restarts where the ramp is, when the stop ends
        self.a[~moving] = xa[~moving]
        self.b[~moving] = xa[~moving]

    def hold(self, k: int, x: float) -> None:
        """Axis ``k`` holds ``x`` [m] (no segment, no stop)."""
        self.a[k] = self.b[k] = x
        self.stopping[k] = False

    def start_stop(self, k: int, t: float, kind: str, dec: float) -> None:
        """Begin a stop of axis ``k`` at ``t``: a ramp with ``dec`` [m/s^2] for the ramp kinds, else a hold."""
        x = float(self.position(t)[k])
        v = self.slope(k, t)
        self.stopping[k] = True
        self.stop_x[k], self.stop_t[k] = x, t
        if kind in RAMP_KINDS:
            self.stop_v[k], self.stop_dec[k] = v, max(dec, 1e-6)
        else:
            self.stop_v[k], self.stop_dec[k] = 0.0, np.inf

    def ramp_end(self, k: int) -> float:
        """Plant time at which the stop ramp of ``k`` reaches standstill."""
        dec = self.stop_dec[k]
        return float(self.stop_t[k] + (abs(self.stop_v[k]) / dec if math.isfinite(dec) else 0.0))
