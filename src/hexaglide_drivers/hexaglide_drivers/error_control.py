"""Error control of the master (CiA 301): its own heartbeat, node guarding requests to the drives that have no
heartbeat producer, the watch over every drive's heartbeat or guarding answers, boot-up messages and EMCYs.

One :class:`DriveLink` per drive holds what the bus said about it (heartbeat / guarding state, TPDO buffers, EMCY
history); :class:`ErrorControl` updates the links from canopen's callbacks and, on every :meth:`ErrorControl.tick`
(the master's service thread, or the cycle while it runs), sends what is due and reports a lost drive.
"""
from __future__ import annotations

import collections
import logging
import threading
import time
from typing import Callable, Sequence

import can
import canopen

from . import cia301 as co
from . import cia402 as ds
from .config import DriveConfig
from .drive_probe import DriveFacts

log = logging.getLogger("hexaglide_drivers.master")

#: add_fault(key, text): latch a fault (the master's)
AddFault = Callable[[str, str], None]


class DriveLink:
    """What the bus said about one drive: heartbeat / node guarding, TPDO buffers, EMCY history, loss flag."""

    def __init__(self, name: str, node_id: int, n_tpdo: int):
        self.name = name
        self.node_id = node_id
        self.hb_time: float | None = None        # monotonic time of the last heartbeat / guarding answer
        self.hb_state: int | None = None         # the NMT state it reported
        self.bootup = threading.Event()
        self.tpdo_data: list[bytes | None] = [None] * n_tpdo
        self.tpdo_count = [0] * n_tpdo
        self.tpdo_seen = [0] * n_tpdo
        self.missed_tpdo = 0
        self.emcy: collections.deque = collections.deque(maxlen=32)  # (monotonic time, code, register, text)
        self.emcy_pending: list[tuple] = []
        self.lost = False
        self.identity = ""
        self.facts: DriveFacts | None = None     # what configure() learned (sdo_setup.DriveSetup.probe)
        self.guarding = False                     # node guarding instead of its heartbeat
        self.next_guard = 0.0                     # monotonic time of the next guarding RTR
        self.toggle: int | None = None            # toggle bit of the last guarding answer

    @property
    def label(self) -> str:
        return f"{self.name} (node {self.node_id})"


class ErrorControl:
    """Master heartbeat, node guarding requests and the watch over the drives of ``links``."""

    def __init__(self, cfg: DriveConfig, bus: can.BusABC, network: canopen.Network, links: Sequence[DriveLink],
                 add_fault: AddFault, bus_failed: Callable[[str], None]):
        self.cfg = cfg
        self.bus = bus
        self.network = network
        self.links = list(links)
        self.add_fault = add_fault
        self.bus_failed = bus_failed
        self.next_heartbeat = 0.0
        self.lost_detected_at: float | None = None     # monotonic time the last loss was detected
        self.lost_last_heartbeat: float | None = None  # ... and the time of that drive's last heartbeat

    def attach(self, nodes: Sequence[canopen.RemoteNode]) -> None:
        """Subscribe to every drive's error control channel and EMCY."""
        for link, node in zip(self.links, nodes):
            self.network.subscribe(co.ERROR_CONTROL_BASE + link.node_id, self._error_control_cb(link))
            node.emcy.add_callback(self._emcy_cb(link))

    def _error_control_cb(self, link: DriveLink):
        def cb(can_id, data, timestamp):
            st = data[0] & 0x7F if data else None
            if link.guarding and data and st != co.NMT_BOOTUP:
                toggle = data[0] & co.GUARD_TOGGLE
                if toggle == link.toggle:
                    return                         # CiA 301: an answer that does not toggle is not an answer
                link.toggle = toggle
            link.hb_time = time.monotonic()
            link.hb_state = st
            if st == co.NMT_BOOTUP:
                link.bootup.set()
        return cb

    @staticmethod
    def _emcy_cb(link: DriveLink):
        def cb(entry):
            item = (time.monotonic(), entry.code, entry.register, ds.describe_emcy(entry.code))
            link.emcy.append(item)
            if entry.code != co.EMCY_ERROR_RESET:
                link.emcy_pending.append(item)
        return cb

    # ------------------------------------------------------------------ configure
    def reset(self) -> None:
        """Before an NMT reset of all drives: forget boot-ups, heartbeats, guarding and losses."""
        for link in self.links:
            link.bootup.clear()
            link.lost = False
            link.hb_time = None
            link.guarding = False
            link.toggle = None

    def wait_boot(self, timeout: float, answers: Callable[[int], bool]) -> list[str]:
        """Wait for the boot-up messages; a drive whose boot-up was missed but that ``answers`` SDO is taken with a
        warning. Returns the drives that are missing."""
        deadline = time.monotonic() + timeout
        for link in self.links:
            link.bootup.wait(max(0.0, deadline - time.monotonic()))
        missing = []
        for k, link in enumerate(self.links):
            if link.bootup.is_set():
                continue
            if answers(k):
                log.warning("%s: no boot-up message within %g s, but it answers SDO", link.label, timeout)
            else:
                missing.append(link.label)
        return missing

    def start(self, guarding: Sequence[bool]) -> None:
        """After the SDO configuration: node guarding for the drives without a heartbeat producer."""
        for link, g in zip(self.links, guarding):
            link.guarding = bool(g)
            link.next_guard = 0.0
            link.hb_state = None

    def not_operational(self) -> list[str]:
        return [f"{link.name}={co.NMT_STATE_NAMES.get(link.hb_state, link.hb_state)}" for link in self.links
                if link.hb_state != co.NMT_OPERATIONAL]

    # ------------------------------------------------------------------ every tick
    def tick(self, now: float, watch: bool) -> None:
        """Master heartbeat and guarding requests when due; with ``watch``, report drives gone silent."""
        cfg = self.cfg
        if now >= self.next_heartbeat:
            try:
                self.network.send_message(co.ERROR_CONTROL_BASE + cfg.master_node_id, bytes([co.NMT_OPERATIONAL]))
            except Exception as e:  # noqa: BLE001 - bus gone: keep supervising, report once
                self.bus_failed(f"heartbeat send: {e}") if watch else log.debug("heartbeat: %s", e)
            self.next_heartbeat = max(self.next_heartbeat + cfg.master_heartbeat_period, now)
        for link in self.links:
            if link.guarding and now >= link.next_guard:
                try:
                    self.bus.send(can.Message(arbitration_id=co.ERROR_CONTROL_BASE + link.node_id,
                                              is_remote_frame=True, dlc=1, is_extended_id=False))
                except (can.CanError, OSError) as e:
                    self.bus_failed(f"guarding request: {e}") if watch else log.debug("guard: %s", e)
                link.next_guard = max(link.next_guard + cfg.heartbeat_period, now)
        if not watch:
            return
        limit = cfg.heartbeat_timeout
        for link in self.links:
            t = link.hb_time
            if t is not None and now - t > limit and not link.lost:
                link.lost = True
                what = "node guarding answers lost" if link.guarding else "heartbeat lost"
                self.add_fault(f"hb:{link.name}", f"{link.label}: {what} (silent {now - t:.3f} s > {limit:.3f} s = "
                               f"{cfg.heartbeat_loss_factor:g} periods)")
                self.lost_detected_at = now
                self.lost_last_heartbeat = t
            elif t is not None and now - t <= limit and link.lost:
                link.lost = False
