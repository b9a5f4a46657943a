"""The contract between the drive master and whatever runs in its cycle (docs/CONTRACTS.md).

``DriveMaster.run`` calls ``cycle_fn(CycleFeedback) -> CycleCommand`` once per SYNC period. These types carry no
CANopen: the HIL side imports them without importing the ``canopen`` library.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

__all__ = ["CycleFeedback", "CycleCommand", "CycleTiming", "DriveError"]


class DriveError(RuntimeError):
    """A drive did not answer or refused a configuration / state change; the message names the slider."""


@dataclass
class CycleFeedback:
    """What the drives reported for the previous SYNC (arrays per slider, shape (6,))."""

    t: float                       # time.monotonic() of this cycle's deadline [s]
    cycle: int
    position: np.ndarray           # [m]
    velocity: np.ndarray           # [m/s] (0x606C when mapped, else position difference over the SYNC period)
    force: np.ndarray              # [N] torque actual through the feed constant
    statusword: np.ndarray         # uint16
    state: list[str]               # CiA 402 state names
    fresh: np.ndarray              # bool: a TPDO arrived for the previous SYNC
    faults: list[str]              # active (latched) faults, empty when healthy
    all_enabled: bool              # all six in OPERATION ENABLED
    homed: bool
    halted: bool = False           # the synchronized halt is latched (recover() clears it)
    following_error: Optional[np.ndarray] = None   # [m] drive-side 0x60F4 (demand - actual) when mapped in a TPDO

    @classmethod
    def simulated(cls, position: np.ndarray, velocity: np.ndarray | None = None, force: np.ndarray | None = None,
                  homed: bool = True, enabled: bool = True, faults: Sequence[str] = (), t: float = 0.0,
                  cycle: int = 0) -> "CycleFeedback":
        """Feedback of drives simulated in-process (no bus): all fresh, all enabled unless told otherwise."""
        n = len(position)
        state = "OPERATION ENABLED" if enabled else "SWITCH ON DISABLED"
        return cls(t=t, cycle=cycle, position=np.array(position, dtype=float),
                   velocity=np.zeros(n) if velocity is None else np.array(velocity, dtype=float),
                   force=np.zeros(n) if force is None else np.array(force, dtype=float),
                   statusword=np.full(n, 0x0237 if enabled else 0x0250, dtype=np.int64), state=[state] * n,
                   fresh=np.ones(n, dtype=bool), faults=list(faults), all_enabled=enabled, homed=homed)


@dataclass
class CycleCommand:
    """Slider command for the next SYNC. velocity -> 0x60B1 and force -> 0x60B2 when they are mapped."""

    position: np.ndarray           # [m]
    velocity: Optional[np.ndarray] = None   # [m/s]
    force: Optional[np.ndarray] = None      # [N]


class CycleTiming:
    """Ring buffers of the cycle timing (ns, int64) and their statistics."""

    def __init__(self, period: float, tolerance: float, size: int = 1 << 18):
        self.period_ns = int(round(period * 1e9))
        self.tolerance_ns = int(round(tolerance * period * 1e9))
        self.size = size
        self.sync_ns = np.zeros(size, dtype=np.int64)     # time the SYNC left
        self.late_ns = np.zeros(size, dtype=np.int64)     # SYNC time - deadline
        self.compute_ns = np.zeros(size, dtype=np.int64)  # wake-up -> RPDOs written (feedback + cycle_fn + RPDOs)
        self.count = 0
        self.missed = 0          # SYNC later than the tolerance after its deadline (incl. skipped deadlines)
        self.skipped = 0         # deadlines dropped entirely because a cycle overran a whole period

    def reset(self) -> None:
        self.count = self.missed = self.skipped = 0

    def record(self, sync_ns: int, late_ns: int, compute_ns: int) -> None:
        i = self.count % self.size
        self.sync_ns[i] = sync_ns
        self.late_ns[i] = late_ns
        self.compute_ns[i] = compute_ns
        self.count += 1
        if late_ns > self.tolerance_ns:
            self.missed += 1

    def stats(self) -> dict:
        """Counts, and p50/p99/max/mean of period, jitter, lateness and compute [ms] over the ring."""
        n = min(self.count, self.size)
        out = {"cycles": self.count, "missed": self.missed, "skipped": self.skipped,
               "missed_fraction": (self.missed / max(1, self.count + self.skipped)),
               "period_nominal_ms": self.period_ns / 1e6, "tolerance_ms": self.tolerance_ns / 1e6}
        if n < 3:
            return out
        start = (self.count - n) % self.size
        idx = (np.arange(n) + start) % self.size
        sync = self.sync_ns[idx]
        per = np.diff(sync) / 1e6
        jit = np.abs(per - self.period_ns / 1e6)
        late = self.late_ns[idx] / 1e6
        comp = self.compute_ns[idx] / 1e6
        for name, arr in (("period_ms", per), ("jitter_ms", jit), ("late_ms", late), ("compute_ms", comp)):
            out[name] = {"p50": float(np.percentile(arr, 50)), "p99": float(np.percentile(arr, 99)),
                         "max": float(np.max(arr)), "mean": float(np.mean(arr))}
        return out
