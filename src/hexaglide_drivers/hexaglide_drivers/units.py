"""Unit scaling between slider SI values and drive units (vectorised over the six axes).

Position: lambda [m] <-> position increments (CiA 402 position factor 1: one user unit = one encoder increment)::

    inc = sign * lambda * counts_per_rev * gear_ratio / feed_constant + offset

Velocity [m/s] <-> increments/s (same factor, no offset). Force along the rail [N] <-> motor torque in per mille of
the rated torque 0x6076 through the feed constant (ideal toothed-belt transmission, F = 2 pi T i / feed)::

    T = F * feed_constant / (2 pi gear_ratio),   permille = 1000 * sign * T / rated_torque
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

INT32_MIN, INT32_MAX = -(2 ** 31), 2 ** 31 - 1
INT16_MIN, INT16_MAX = -(2 ** 15), 2 ** 15 - 1


@dataclass(frozen=True)
class AxisScaling:
    """Per-axis scaling parameters, each an array of shape (n,)."""

    feed_constant: np.ndarray     # slider travel per revolution of the pulley [m/rev]
    counts_per_rev: np.ndarray    # encoder increments per motor revolution
    gear_ratio: np.ndarray        # motor revolutions per pulley revolution
    sign: np.ndarray              # +1 / -1: drive positive direction along +lambda or -lambda
    offset: np.ndarray            # increments at lambda = 0 (absolute encoder offset / home offset)
    rated_torque: np.ndarray      # motor rated torque 0x6076 [N m]

    @property
    def inc_per_m(self) -> np.ndarray:
        """Increments per metre of slider travel (signed)."""
        return self.sign * self.counts_per_rev * self.gear_ratio / self.feed_constant

    @property
    def newton_per_permille(self) -> np.ndarray:
        """Force along the rail per per-mille of rated torque (signed) [N/permille]."""
        return self.sign * (self.rated_torque / 1000.0) * 2.0 * math.pi * self.gear_ratio / self.feed_constant

    # -------------------------------------------------------------- position
    def position_to_inc(self, lam: np.ndarray) -> np.ndarray:
        """Slider position [m] -> int64 increments, saturated to int32 (callers check limits first)."""
        inc = np.rint(np.asarray(lam, dtype=float) * self.inc_per_m + self.offset)
        return np.clip(inc, INT32_MIN, INT32_MAX).astype(np.int64)

    def inc_to_position(self, inc: np.ndarray) -> np.ndarray:
        return (np.asarray(inc, dtype=float) - self.offset) / self.inc_per_m

    # -------------------------------------------------------------- velocity
    def velocity_to_inc(self, v: np.ndarray) -> np.ndarray:
        inc = np.rint(np.asarray(v, dtype=float) * self.inc_per_m)
        return np.clip(inc, INT32_MIN, INT32_MAX).astype(np.int64)

    def inc_to_velocity(self, inc: np.ndarray) -> np.ndarray:
        return np.asarray(inc, dtype=float) / self.inc_per_m

    def abs_velocity_to_inc(self, v: np.ndarray) -> np.ndarray:
        """Unsigned velocity magnitude [m/s] -> increments/s (for 0x607F, 0x6099)."""
        return np.rint(np.abs(np.asarray(v, dtype=float) * self.inc_per_m)).astype(np.int64)

    def abs_accel_to_inc(self, a: np.ndarray) -> np.ndarray:
        """Unsigned acceleration magnitude [m/s^2] -> increments/s^2 (for 0x6085, 0x609A)."""
        return np.rint(np.abs(np.asarray(a, dtype=float) * self.inc_per_m)).astype(np.int64)

    def length_to_inc(self, d: np.ndarray) -> np.ndarray:
        """Unsigned length [m] -> increments (following-error window 0x6065)."""
        return np.rint(np.abs(np.asarray(d, dtype=float) * self.inc_per_m)).astype(np.int64)

    # -------------------------------------------------------------- force
    def force_to_permille(self, force: np.ndarray) -> np.ndarray:
        pm = np.rint(np.asarray(force, dtype=float) / self.newton_per_permille)
        return np.clip(pm, INT16_MIN, INT16_MAX).astype(np.int64)

    def permille_to_force(self, pm: np.ndarray) -> np.ndarray:
        return np.asarray(pm, dtype=float) * self.newton_per_permille

    def limits_to_inc(self, lam_min: np.ndarray, lam_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Software limits [m] -> (min, max) increments; swapped where sign < 0."""
        a = self.position_to_inc(lam_min)
        b = self.position_to_inc(lam_max)
        return np.minimum(a, b), np.maximum(a, b)
