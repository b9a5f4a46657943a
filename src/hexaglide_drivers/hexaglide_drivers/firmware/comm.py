"""CiA 301 communication services of one mock drive besides SDO and PDO: EMCY with the error register, the
heartbeat producer (0x1017), node guarding and life guarding (0x100C / 0x100D), the heartbeat consumer (0x1016)
and the SYNC window (0x1006). Each is a small object with the state it owns; :class:`DriveFirmware` calls them.
"""
from __future__ import annotations

import struct
from typing import Callable, Optional

from canopen.sdo import SdoAbortedError

from .. import cia301 as co
from .. import cia402 as ds
from .objects import ObjectStore

Send = Callable[[int, bytes], None]

FAULT, CONDITION = "fault", "condition"     # an error cleared by a fault reset / when its condition is gone


class Emergency:
    """EMCY producer and error register 0x1001 / error code 0x603F, consistent with every EMCY sent.

    An active error sets its register bits (:func:`cia301.error_register_bits`); clearing one sends the "error
    reset" EMCY (code 0x0000) with the register that remains. No EMCY leaves the drive in NMT STOPPED.
    """

    def __init__(self, store: ObjectStore, send: Send, nmt_state: Callable[[], int]):
        self.store = store
        self.send = send
        self.nmt_state = nmt_state
        self.errors: dict[int, str] = {}          # active error code -> FAULT | CONDITION
        self.code = 0                              # 0x603F: the last error that occurred (0 when none is active)
        self.sent: list[tuple[int, int]] = []      # (code, register) of every EMCY sent, for diagnostics

    @property
    def register(self) -> int:
        reg = 0
        for code in self.errors:
            reg |= co.error_register_bits(code)
        return reg

    def reset(self) -> None:
        self.errors.clear()
        self.code = 0

    def raise_error(self, code: int, kind: str) -> bool:
        """Make ``code`` active and send its EMCY; False when it was active already."""
        if code in self.errors:
            return False
        self.errors[code] = kind
        self.code = code
        self._emcy(code)
        return True

    def clear(self, code: int) -> None:
        """The condition behind ``code`` is gone: remove it and send the error reset EMCY."""
        if self.errors.pop(code, None) is None:
            return
        self.code = next(reversed(self.errors), 0)
        self._emcy(co.EMCY_ERROR_RESET)

    def clear_faults(self) -> None:
        """Fault reset: the errors that put the drive in FAULT are acknowledged."""
        faults = [c for c, kind in self.errors.items() if kind == FAULT]
        for c in faults:
            del self.errors[c]
        if faults:
            self.code = next(reversed(self.errors), 0)
            self._emcy(co.EMCY_ERROR_RESET)

    def _emcy(self, code: int) -> None:
        if self.nmt_state() == co.NMT_STOPPED:
            return
        cob = self.store.get(co.EMCY_COB_ID, 0, co.EMCY_BASE + self.store.node_id)
        if cob & co.COB_INVALID:
            return
        reg = self.register
        self.sent.append((code, reg))
        self.send(cob & co.COB_ID_MASK, struct.pack("<HB5x", code, reg))


class HeartbeatProducer:
    """0x1017: a heartbeat every period, and one at once when the NMT state changes."""

    def __init__(self, store: ObjectStore):
        self.store = store
        self.next = 0.0                            # monotonic time of the next heartbeat (0 = now)

    @property
    def period(self) -> float:
        return self.store.get(co.PRODUCER_HEARTBEAT, 0, 0) / 1000.0

    def restart(self, now: float) -> None:
        """The period was written: the next heartbeat one (new) period from now."""
        self.next = now + self.period

    def state_changed(self) -> None:
        self.next = 0.0

    def due(self, now: float) -> bool:
        """True when a heartbeat must leave now; schedules the next one (never two within one period)."""
        p = self.period
        if p <= 0 or now < self.next:
            return False
        self.next = self.next + p if self.next and self.next + p > now else now + p
        return True


class NodeGuard:
    """Node guarding (answer the master's RTR, toggle bit 7) and life guarding (0x100C x 0x100D)."""

    def __init__(self, store: ObjectStore):
        self.store = store
        self.toggle = 0
        self.last: Optional[float] = None          # last guarding RTR
        self.lost = False

    def reset(self) -> None:
        self.toggle = 0
        self.last = None
        self.lost = False

    @property
    def active(self) -> bool:
        """Node guarding is used when the drive does not produce heartbeats (CiA 301)."""
        return self.store.has(co.GUARD_TIME) and self.store.get(co.PRODUCER_HEARTBEAT, 0, 0) == 0

    def answer(self, nmt_state: int, now: float) -> bytes:
        """The response to a guarding RTR: toggle bit + NMT state."""
        data = bytes([self.toggle | (nmt_state & 0x7F)])
        self.toggle ^= co.GUARD_TOGGLE
        self.last = now
        return data

    @property
    def lifetime(self) -> float:
        return self.store.get(co.GUARD_TIME, 0, 0) * self.store.get(co.LIFE_TIME_FACTOR, 0, 0) / 1000.0

    def expired(self, now: float) -> bool:
        """Life guarding: the master's RTRs stopped for longer than the life time (reported once)."""
        life = self.lifetime
        if self.lost or not self.active or life <= 0 or self.last is None or now - self.last <= life:
            return False
        self.lost = True
        return True


class HeartbeatConsumer:
    """0x1016: watches the heartbeat of every node listed; armed by that node's first heartbeat."""

    def __init__(self, store: ObjectStore):
        self.store = store
        self.seen: dict[int, float] = {}           # node id -> time of its last heartbeat
        self.lost: set[int] = set()
        store.validators[co.CONSUMER_HEARTBEAT] = self.validate

    def reset(self) -> None:
        self.seen.clear()
        self.lost.clear()

    def entries(self) -> list[tuple[int, float]]:
        """(node id, consumer time [s]) of the active entries."""
        out = []
        for s in self.store.subs(co.CONSUMER_HEARTBEAT):
            v = self.store.get(co.CONSUMER_HEARTBEAT, s, 0)
            node, ms = (v >> 16) & 0xFF, v & 0xFFFF
            if node and ms:
                out.append((node, ms / 1000.0))
        return out

    def validate(self, index: int, sub: int, value: int) -> None:
        if sub == 0:
            return
        if value >> 24:
            raise SdoAbortedError(co.ABORT_INVALID_VALUE)
        node, ms = (value >> 16) & 0xFF, value & 0xFFFF
        if node > 127:
            raise SdoAbortedError(co.ABORT_INVALID_VALUE)
        for s in self.store.subs(co.CONSUMER_HEARTBEAT):
            other = self.store.get(co.CONSUMER_HEARTBEAT, s, 0)
            if s != sub and node and ms and (other >> 16) & 0xFF == node and other & 0xFFFF:
                raise SdoAbortedError(co.ABORT_PARAMETER_INCOMPATIBLE)   # one consumer time per node id

    def heartbeat(self, node: int, now: float) -> bool:
        """A heartbeat of ``node`` arrived; True when it had been lost (its error may clear)."""
        self.seen[node] = now
        if node in self.lost:
            self.lost.discard(node)
            return True
        return False

    def expired(self, now: float) -> list[int]:
        """Nodes whose heartbeat just stopped for longer than their consumer time."""
        out = []
        for node, limit in self.entries():
            t = self.seen.get(node)
            if t is not None and node not in self.lost and now - t > limit:
                self.lost.add(node)
                out.append(node)
        return out


class SyncWindow:
    """SYNC consumer watchdog from 0x1006 (communication cycle period): armed by a SYNC received while the drive
    follows cyclic set-points (OPERATION ENABLED in CSP / IP), lost after 1.5 periods without SYNC - never sooner
    than ``floor`` [s] (``mock.sync_timeout``: the tolerance of a loaded simulation machine)."""

    FACTOR = 1.5

    def __init__(self, store: ObjectStore, floor: float):
        self.store = store
        self.floor = floor
        self.armed = False
        self.lost = False
        self.last: Optional[float] = None

    @property
    def timeout(self) -> Optional[float]:
        period = self.store.get(co.COMM_CYCLE_PERIOD, 0, 0) * 1e-6
        return max(self.FACTOR * period, self.floor) if period > 0 else None

    def sync(self, now: float, cyclic: bool) -> bool:
        """A SYNC arrived; True when it ends a SYNC loss."""
        self.last = now
        self.armed = cyclic
        if self.lost:
            self.lost = False
            return True
        return False

    def disarm(self) -> None:
        self.armed = False

    def expired(self, now: float) -> bool:
        limit = self.timeout
        if not self.armed or self.lost or limit is None or self.last is None or now - self.last <= limit:
            return False
        self.lost = True
        self.armed = False
        return True


#: EMCY raised for each lost connection
LOSS_CODES = {"heartbeat": co.EMCY_LIFE_GUARD_HEARTBEAT, "guarding": co.EMCY_LIFE_GUARD_HEARTBEAT,
              "sync": ds.EMCY_SYNC_LOST}
