"""Supervision of the drive set by the master: the latched faults, the synchronized-halt latch and the per-cycle
checks of the received feedback (EMCY, CiA 402 state, NMT state, missed TPDOs, implausible position steps).

A fault is latched under its key until the next enable / recover (:meth:`Supervision.rearm`); it comes from the
cycle, the heartbeat consumer or the transport (any thread, hence the lock). While the drives are armed, any fault
latches the halt: the sequencer then puts the quick stop into the RPDOs of all six before the same SYNC, and
:attr:`Supervision.halt_log` records the cycle, the reason and the controlwords sent.
"""
from __future__ import annotations

import logging
import threading
from typing import Sequence

import numpy as np

from . import cia301 as co
from . import cia402 as ds
from .config import DriveConfig
from .error_control import DriveLink
from .process_image import ProcessImage
from .sequencer import Sequencer
from .units import AxisScaling

log = logging.getLogger("hexaglide_drivers.master")


class Supervision:
    """Latched faults and the synchronized-halt latch of ``cfg.n`` drives."""

    def __init__(self, cfg: DriveConfig) -> None:
        self.cfg = cfg
        self.lock = threading.RLock()
        self._faults: dict[str, str] = {}     # key -> text (latched until rearm)
        self.halted = False
        self.halt_reason = ""
        self.halt_cycle = -1
        self.halt_request: str | None = None  # asked by another thread, latched by the next cycle
        self.halt_log: list[dict] = []        # every synchronized halt: cycle, reason, commanded controlwords

    # ------------------------------------------------------------------ faults
    def add_fault(self, key: str, text: str) -> None:
        with self.lock:
            if key not in self._faults:
                self._faults[key] = text
                log.error("fault: %s", text)

    def faults(self) -> list[str]:
        with self.lock:
            return list(self._faults.values())

    def clear(self) -> None:
        """Forget the latched faults (configure)."""
        with self.lock:
            self._faults.clear()

    def rearm(self, axes: Sequence[DriveLink] = ()) -> None:
        """Before an enable / recover: forget the faults (and the per-drive EMCY, TPDO and heartbeat-loss state of
        ``axes``) and release the halt latch."""
        with self.lock:
            self._faults.clear()
            for ax in axes:
                ax.emcy_pending.clear()
                ax.missed_tpdo = 0
                ax.lost = False
        self.halted = False
        self.halt_reason = ""

    # ------------------------------------------------------------------ halt latch
    def latch_halt(self, reason: str, cycle: int) -> None:
        if not self.halted:
            self.halted = True
            self.halt_reason = reason
            self.halt_cycle = cycle
            log.warning("synchronized halt at cycle %d: %s", cycle, reason)

    def log_halt(self, cw: np.ndarray, cycle: int) -> None:
        """Record the controlwords of the cycle that sends a newly latched halt."""
        if self.halted and (not self.halt_log or self.halt_log[-1]["cycle"] != self.halt_cycle):
            self.halt_log.append({"cycle": self.halt_cycle, "reason": self.halt_reason,
                                  "controlwords": [int(c) for c in cw], "sent_cycle": cycle})

    # ------------------------------------------------------------------ the cycle's checks
    def check(self, axes: Sequence[DriveLink], img: ProcessImage, scaling: AxisScaling, seq: Sequencer,
              fresh: np.ndarray, first: bool, cycle: int) -> None:
        """The checks of one cycle's feedback; latches the halt on a fault while armed (or enabling)."""
        cfg = self.cfg
        sequencing = seq.request is not None   # a reset / enable sequence: states lag by two cycles
        for k, ax in enumerate(axes):
            if ax.emcy_pending:
                pend, ax.emcy_pending = ax.emcy_pending, []
                for (_, code, reg, text) in pend:
                    self.add_fault(f"emcy:{ax.name}:{code:04X}", f"{ax.name}: EMCY 0x{code:04X} {text} "
                                   f"(error register 0x{reg:02X})")
            st = img.state[k]
            if sequencing:
                pass
            elif st == ds.FAULT or st == ds.FAULT_REACTION:
                self.add_fault(f"state:{ax.name}", f"{ax.name}: drive in {st} (statusword 0x{int(img.statusword[k]):04X})")
            elif seq.armed and st == ds.QUICK_STOP_ACTIVE and not self.halted:
                self.add_fault(f"state:{ax.name}", f"{ax.name}: drive quick-stopped on its own")
            if seq.armed and ax.hb_state is not None and ax.hb_state != co.NMT_OPERATIONAL:
                self.add_fault(f"nmt:{ax.name}",
                               f"{ax.name}: NMT state {co.NMT_STATE_NAMES.get(ax.hb_state, ax.hb_state)}")
            if ax.missed_tpdo >= cfg.max_missed_tpdo:
                self.add_fault(f"tpdo:{ax.name}", f"{ax.name}: no TPDO for {ax.missed_tpdo} cycles")
            if fresh[k] and seq.armed and not first:
                step = abs(img.pos[k] - img.prev_pos[k]) / abs(scaling.inc_per_m[k])
                lim = cfg.max_command_step_factor * cfg.max_velocity[k] * cfg.cycle_period + cfg.following_error_window[k]
                if step > lim:
                    self.add_fault(f"jump:{ax.name}", f"{ax.name}: implausible position step {step * 1e3:.2f} mm "
                                   f"in one cycle (> {lim * 1e3:.2f} mm)")
                    img.pos[k] = img.prev_pos[k]     # reject the sample, keep the last plausible one
                    if not img.has_velocity_actual:
                        img.vel[k] = 0.0
        if self.halt_request is not None:
            self.latch_halt(self.halt_request, cycle)
            self.halt_request = None
        if self._faults and not self.halted and (seq.armed or seq.target == "enabled"):
            self.latch_halt("; ".join(self.faults()), cycle)
