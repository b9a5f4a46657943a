"""User units of one mock drive: the drive's position / velocity / acceleration units against the plant's metres.

Internally the drive counts encoder increments: ``inc = x * inc_per_m + enc_offset + home_shift`` (x [m] on the motor
side of the belt). Its objects (0x6064, 0x607A, 0x60C1, 0x607D, 0x6065, 0x60B1, 0x606C, 0x6085, ...) are in user
units, ``factors()`` increments each: the factor group 0x6093 / 0x6094 / 0x6097, else the feed constant chain
0x608F x 0x6091 / 0x6092, else 1 (:meth:`ObjectStore.unit_factors`). They follow every write to those objects.
"""
from __future__ import annotations

from .. import cia301 as co
from .. import cia402 as ds
from .objects import ObjectStore


class UserUnits:
    """Conversions between metres and the user units of the drive whose dictionary is ``store``."""

    def __init__(self, store: ObjectStore, inc_per_m: float, enc_offset: float):
        self.store = store
        self.inc_per_m = inc_per_m          # increments per metre (signed: scaling.sign)
        self.enc_offset = enc_offset        # raw increments at lambda = 0
        self.home_shift = 0.0               # [increments] set by homing on the current position
        self._f = (1.0, 1.0, 1.0)           # factors and the store version they were computed at
        self._fv = -1

    def factors(self) -> tuple[float, float, float]:
        v = self.store.version
        if self._fv != v:
            self._f = self.store.unit_factors()
            self._fv = v
        return self._f

    def position(self, x: float) -> float:
        """[m] -> position user units."""
        return (x * self.inc_per_m + self.enc_offset + self.home_shift) / self.factors()[0]

    def metres(self, user: float) -> float:
        """Position user units -> [m]."""
        return (user * self.factors()[0] - self.enc_offset - self.home_shift) / self.inc_per_m

    def velocity(self, v: float) -> float:
        """[m/s] -> velocity user units."""
        return v * self.inc_per_m / self.factors()[1]

    def velocity_mps(self, user: float) -> float:
        return user * self.factors()[1] / self.inc_per_m

    def length_m(self, user: float) -> float:
        """A length (window, distance) in position user units -> [m]."""
        return abs(user * self.factors()[0] / self.inc_per_m)

    def difference(self, dx: float) -> float:
        """A position difference [m] -> position user units (signed)."""
        return dx * self.inc_per_m / self.factors()[0]

    def accel_mps2(self, user: float) -> float:
        return abs(user * self.factors()[2] / self.inc_per_m)

    def stop_deceleration(self, kind: str) -> float:
        """[m/s^2] of a stop ramp: quick stop 0x6085, slow down 0x6084 (else 0x6085)."""
        quick = self.store.get(ds.QUICK_STOP_DECELERATION, 0, 0)
        user = self.store.get(ds.PROFILE_DECELERATION, 0, quick) if kind == ds.STOP_SLOW_DOWN else quick
        return self.accel_mps2(user) if user else 1.0

    def interpolation_period(self, default: float) -> float:
        """[s] 0x60C2 (value x 10^index), else the communication cycle period 0x1006, else ``default``."""
        value, index = self.store.get(ds.IP_PERIOD, 1), self.store.get(ds.IP_PERIOD, 2)
        if value is not None and index is not None:
            p = value * 10.0 ** (index - 256 if index > 127 else index)
            if 1e-4 <= p <= 1.0:
                return p
        us = self.store.get(co.COMM_CYCLE_PERIOD, 0, 0)
        return us * 1e-6 if 100 <= us <= 1_000_000 else default
