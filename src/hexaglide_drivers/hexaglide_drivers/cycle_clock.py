"""The clock of the master's cycle: absolute SYNC deadlines on ``time.monotonic_ns`` with an adaptive compute lead.

Each period the cycle wakes ``lead`` before the deadline (:meth:`CycleClock.wake`), does its work (receive,
feedback, cycle_fn, RPDOs), then :meth:`CycleClock.release` waits for the deadline itself and the SYNC leaves.
The lead adapts to the p99 of that work + 0.1 ms, within [0.1 ms, ``cycle.max_lead`` x period]. Deadlines a cycle
overran entirely are dropped and counted. Waiting sleeps coarsely until ``cycle.spin_margin`` before the target,
then spins with ``sleep(0)`` so other threads keep the GIL when they need it.

As a context manager the clock puts the thread in real-time conditions for the run: SCHED_FIFO with
``cycle.realtime_priority`` (Linux, this thread only; when permitted), ``gc.freeze()`` and the GIL switch interval
``cycle.gil_switch_interval``; all undone on exit.
"""
from __future__ import annotations

import gc
import logging
import os
import sys
import time
from typing import Callable

import numpy as np

from .config import DriveConfig
from .cycle import CycleTiming

log = logging.getLogger("hexaglide_drivers.master")


class CycleClock:
    """Deadlines, lead and timing records of one run of the cycle."""

    def __init__(self, cfg: DriveConfig, timing: CycleTiming):
        self.cfg = cfg
        self.timing = timing
        self.period_ns = timing.period_ns
        self.spin_ns = int(cfg.spin_margin * 1e9)
        self.lead_max = int(cfg.max_lead * self.period_ns)
        self.lead = int(min(self.lead_max, max(1e5, cfg.initial_lead * self.period_ns)))
        self.realtime = False
        self.deadline = 0                       # [ns] monotonic time of the next SYNC
        self.cycles = 0
        self._work = np.zeros(256, dtype=np.int64)
        self._old_switch = sys.getswitchinterval()

    # ------------------------------------------------------------------ real-time conditions
    def __enter__(self) -> "CycleClock":
        self.timing.reset()
        self.realtime = self._enter_realtime()
        gc.collect()
        gc.freeze()
        self._old_switch = sys.getswitchinterval()
        if self.cfg.gil_switch_interval > 0:
            sys.setswitchinterval(self.cfg.gil_switch_interval)
        self.deadline = time.monotonic_ns() + self.period_ns
        return self

    def __exit__(self, *exc) -> None:
        gc.unfreeze()
        sys.setswitchinterval(self._old_switch)
        if self.realtime:
            try:
                os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            except OSError:
                pass

    def _enter_realtime(self) -> bool:
        prio = self.cfg.realtime_priority
        if prio <= 0:
            return False
        try:     # Linux: applies to the calling thread only; the kernel's RT throttling stays in force
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
        except (OSError, AttributeError) as e:
            log.warning("SCHED_FIFO %d not available (%s): normal scheduling", prio, e)
            return False
        log.info("cycle thread runs SCHED_FIFO priority %d", prio)
        return True

    # ------------------------------------------------------------------ one period
    def wake(self) -> tuple[int, int]:
        """Sleep until ``lead`` before the deadline; returns (wake-up time [ns], deadlines skipped)."""
        now = sleep_until(self.deadline - self.lead, self.spin_ns, time.monotonic_ns, time.sleep)
        skipped = 0
        if now - self.deadline > self.period_ns:     # overran whole periods: drop them (counted as missed)
            skipped = int((now - self.deadline) // self.period_ns)
            self.timing.skipped += skipped
            self.timing.missed += skipped
            self.deadline += skipped * self.period_ns
        return now, skipped

    def release(self) -> None:
        """Wait for the deadline itself (the RPDOs are out; the SYNC leaves now)."""
        sleep_until(self.deadline, self.spin_ns, time.monotonic_ns, time.sleep)

    def record(self, t_sync: int, done: int, wake: int) -> None:
        """The SYNC left at ``t_sync``, the work took ``done - wake``: timing, lead, next deadline."""
        self.timing.record(t_sync, t_sync - self.deadline, done - wake)
        c = self.cycles
        self._work[c & 255] = done - wake
        if c & 255 == 255:
            self.lead = int(min(self.lead_max, max(100_000, np.percentile(self._work, 99) + 100_000)))
        self.cycles += 1
        self.deadline += self.period_ns


def sleep_until(target_ns: int, spin_ns: int, mono: Callable[[], int], sleep: Callable[[float], None]) -> int:
    """Sleep until ``target_ns`` (monotonic): coarse sleep, then the last ``spin_ns`` yielding; returns now."""
    while True:
        now = mono()
        rem = target_ns - now
        if rem <= 0:
            return now
        sleep((rem - spin_ns) * 1e-9 if rem > spin_ns else 0)
