"""The CiA 402 sequencer of the running cycle: the device state all drives are driven towards, the request in
progress, and the controlword each drive gets in the next RPDO (:func:`cia402.next_controlword`, one step per
cycle). A request (:meth:`Sequencer.begin`) is done when every drive reports the wanted state - not before three
cycles, since the state a TPDO reports lags the controlword by two SYNCs - and fails at its deadline. The halt
latch overrides the target with the quick stop.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from . import cia402 as ds

#: request target -> the state that completes it
STATE_WANT = {"enabled": ds.OPERATION_ENABLED, "ready": ds.READY, "switched_on": ds.SWITCHED_ON,
              "disabled": ds.SWITCH_ON_DISABLED}
REPORT_LAG = 3                 # cycles before a state reported by TPDO can answer a new controlword


@dataclass
class StateRequest:
    """A CiA 402 state change sequenced by the running cycle."""

    target: str
    first_cycle: int            # the first cycle whose reported states can complete it
    deadline: float             # monotonic


class Sequencer:
    """Target state, fault-reset flag and the request in progress of all drives."""

    def __init__(self) -> None:
        self.target = "disabled"            # enabled | switched_on | ready | disabled
        self.reset_fault = False            # fault reset (bit-7 edge) allowed on the way
        self.armed = False                  # drive states are supervised (an enable was requested)
        self.request: Optional[StateRequest] = None

    def begin(self, target: str, reset_fault: bool, cycle: int, timeout: float) -> None:
        if target not in STATE_WANT:
            raise ValueError(f"state request {target!r}: expected one of {sorted(STATE_WANT)}")
        self.armed = target == "enabled"
        self.reset_fault = reset_fault
        self.target = target
        self.request = StateRequest(target, cycle + REPORT_LAG, time.monotonic() + timeout)

    def settled(self, target: str) -> None:
        """A state change done outside the cycle (over SDO)."""
        self.target = target
        self.armed = target == "enabled"
        self.request = None

    def poll(self, states: Sequence[str], cycle: int, halted: bool, running: bool) -> Optional[tuple[bool, str]]:
        """None while the request runs (or there is none), else (ok, message); the request ends with it."""
        r = self.request
        if r is None:
            return None
        want = STATE_WANT[r.target]
        if cycle >= r.first_cycle and all(s == want for s in states) and not halted:
            self.request, self.reset_fault = None, False
            return True, f"all drives {want}"
        if time.monotonic() > r.deadline or not running:
            self.request, self.reset_fault = None, False
            return False, f"state change to {r.target} timed out"
        return None

    def controlwords(self, states: Sequence[str], prev_cw: np.ndarray, halted: bool, qso: np.ndarray,
                     ip_mode: bool) -> None:
        """The next controlword of every drive, into ``prev_cw`` (in place); IP mode adds bit 4 once enabled."""
        target = "halt" if halted else self.target
        for k, st in enumerate(states):
            cw = ds.next_controlword(st, target, int(prev_cw[k]), self.reset_fault, int(qso[k]))
            if cw == ds.CW_ENABLE_OPERATION and ip_mode and st == ds.OPERATION_ENABLED:
                cw |= ds.CW_BIT4
            prev_cw[k] = cw
