"""Unit scaling between slider SI values and drive units (vectorised over the six axes).

Position: lambda [m] <-> the drive's position units. Encoder increments per metre of slider travel::

    inc = sign * lambda * counts_per_rev * gear_ratio / feed_constant + offset

and the drive reports positions in its user units, ``inc_per_unit`` increments each (CiA 402: the feed constant
chain 0x608F x 0x6091 / 0x6092, or the factor group 0x6093 of DS402 v2 drives such as Festo's; 1 when the drive
counts raw increments). ``offset`` is in increments (the absolute encoder's reading at lambda = 0). Velocity and
acceleration likewise, with ``vel_inc_per_unit`` (0x6094) and ``acc_inc_per_unit`` (0x6097), which default to the
position factor. Force along the rail [N] <-> motor torque in per mille of the rated torque 0x6076 through the feed
constant (ideal toothed-belt transmission, F = 2 pi T i / feed)::

    T = F * feed_constant / (2 pi gear_ratio),   permille = 1000 * sign * T / rated_torque

:func:`AxisScaling.for_drives` derives the master's scaling from what the drives report (sdo_setup.py).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Optional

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
    inc_per_unit: Optional[np.ndarray] = None       # increments per drive position unit (None: 1, raw increments)
    vel_inc_per_unit: Optional[np.ndarray] = None   # (increments/s) per drive velocity unit (None: inc_per_unit)
    acc_inc_per_unit: Optional[np.ndarray] = None   # (increments/s^2) per drive acceleration unit

    def for_drives(self, **fields) -> "AxisScaling":
        """A copy with the values the drives reported (counts_per_rev, gear_ratio, rated_torque, *_per_unit)."""
        return dataclasses.replace(self, **{k: np.asarray(v, dtype=float) for k, v in fields.items()})

    # -------------------------------------------------------------- factors
    def _pos_factor(self) -> np.ndarray:
        return np.ones_like(self.feed_constant) if self.inc_per_unit is None else self.inc_per_unit

    def _vel_factor(self) -> np.ndarray:
        return self._pos_factor() if self.vel_inc_per_unit is None else self.vel_inc_per_unit

    def _acc_factor(self) -> np.ndarray:
        return self._pos_factor() if self.acc_inc_per_unit is None else self.acc_inc_per_unit

    @property
    def inc_per_m_raw(self) -> np.ndarray:
        """Encoder increments per metre of slider travel (signed)."""
        return self.sign * self.counts_per_rev * self.gear_ratio / self.feed_constant

    @property
    def inc_per_m(self) -> np.ndarray:
        """Drive position units per metre of slider travel (signed); increments for a drive without user units."""
        return self.inc_per_m_raw / self._pos_factor()

    @property
    def vel_per_mps(self) -> np.ndarray:
        """Drive velocity units per m/s (signed)."""
        return self.inc_per_m_raw / self._vel_factor()

    @property
    def acc_per_mps2(self) -> np.ndarray:
        """Drive acceleration units per m/s^2 (signed)."""
        return self.inc_per_m_raw / self._acc_factor()

    @property
    def offset_units(self) -> np.ndarray:
        """Position reading at lambda = 0 in drive units."""
        return self.offset / self._pos_factor()

    @property
    def newton_per_permille(self) -> np.ndarray:
        """Force along the rail per per-mille of rated torque (signed) [N/permille]."""
        return self.sign * (self.rated_torque / 1000.0) * 2.0 * math.pi * self.gear_ratio / self.feed_constant

    # -------------------------------------------------------------- position
    def position_to_inc(self, lam: np.ndarray) -> np.ndarray:
        """Slider position [m] -> int64 drive position units, saturated to int32 (callers check limits first)."""
        inc = np.rint(np.asarray(lam, dtype=float) * self.inc_per_m + self.offset_units)
        return np.clip(inc, INT32_MIN, INT32_MAX).astype(np.int64)

    def inc_to_position(self, inc: np.ndarray) -> np.ndarray:
        return (np.asarray(inc, dtype=float) - self.offset_units) / self.inc_per_m

    # -------------------------------------------------------------- velocity
    def velocity_to_inc(self, v: np.ndarray) -> np.ndarray:
        inc = np.rint(np.asarray(v, dtype=float) * self.vel_per_mps)
        return np.clip(inc, INT32_MIN, INT32_MAX).astype(np.int64)

    def inc_to_velocity(self, inc: np.ndarray) -> np.ndarray:
        return np.asarray(inc, dtype=float) / self.vel_per_mps

    def abs_velocity_to_inc(self, v: np.ndarray) -> np.ndarray:
        """Unsigned velocity magnitude [m/s] -> drive velocity units (for 0x607F, 0x6099)."""
        return np.rint(np.abs(np.asarray(v, dtype=float) * self.vel_per_mps)).astype(np.int64)

    def abs_accel_to_inc(self, a: np.ndarray) -> np.ndarray:
        """Unsigned acceleration magnitude [m/s^2] -> drive acceleration units (for 0x6085, 0x609A)."""
        return np.rint(np.abs(np.asarray(a, dtype=float) * self.acc_per_mps2)).astype(np.int64)

    def length_to_inc(self, d: np.ndarray) -> np.ndarray:
        """Unsigned length [m] -> drive position units (following-error window 0x6065)."""
        return np.rint(np.abs(np.asarray(d, dtype=float) * self.inc_per_m)).astype(np.int64)

    # -------------------------------------------------------------- force
    def force_to_permille(self, force: np.ndarray) -> np.ndarray:
        pm = np.rint(np.asarray(force, dtype=float) / self.newton_per_permille)
        return np.clip(pm, INT16_MIN, INT16_MAX).astype(np.int64)

    def permille_to_force(self, pm: np.ndarray) -> np.ndarray:
        return np.asarray(pm, dtype=float) * self.newton_per_permille

    def limits_to_inc(self, lam_min: np.ndarray, lam_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Software limits [m] -> (min, max) drive position units; swapped where sign < 0."""
        a = self.position_to_inc(lam_min)
        b = self.position_to_inc(lam_max)
        return np.minimum(a, b), np.maximum(a, b)
