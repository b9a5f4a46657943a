"""Offset of a wall / ROS clock to ``time.monotonic``, read from bracketed pairs of readings.

A time stamp that goes with a value computed from a monotonic reading must come from the SAME instant: reading the
other clock separately (later in the code) adds whatever the scheduler put between the two reads - up to
milliseconds on a loaded machine - as time jitter of the stamp against its content. ``to_other(mono)`` converts the
monotonic reading itself; the offset is re-read on every :meth:`update` (NTP slews the wall clock) from a pair
``monotonic, other, monotonic`` and kept from the last good pair when the scheduler split the pair by more than
``max_bracket``.
"""
from __future__ import annotations

import time
from typing import Callable


class ClockOffset:
    """other - monotonic [s]; ``read_other()`` returns the other clock in seconds (default ``time.time``)."""

    def __init__(self, read_other: Callable[[], float] = time.time, max_bracket: float = 5e-5):
        self.read_other = read_other
        self.max_bracket = max_bracket
        self.offset = 0.0
        self._good = False
        for _ in range(20):                      # a first good pair (or the best effort)
            if self.update():
                break

    def update(self) -> bool:
        """Re-read the offset; False (offset kept) when the bracketing pair was split by the scheduler."""
        a = time.monotonic()
        w = self.read_other()
        b = time.monotonic()
        if b - a < self.max_bracket or not self._good:
            self.offset = w - 0.5 * (a + b)
            self._good = self._good or b - a < self.max_bracket
            return b - a < self.max_bracket
        return False

    def to_other(self, mono: float) -> float:
        """The other clock's time [s] at the monotonic time ``mono``."""
        return mono + self.offset
