"""One mock CiA 402 drive: NMT slave, SDO server, PDOs, EMCY, error control and the device state machine, over
the object dictionary of its EDS/DCF. The axis it drives (plant, interpolator) is behind :class:`AxisPort`.

NMT gating (CiA 301): PRE-OPERATIONAL answers SDO, sends EMCY and heartbeats, no PDO; OPERATIONAL adds PDOs;
STOPPED only answers NMT and error control (no SDO, no EMCY, no PDO). A PDO configuration is validated when it is
written (:mod:`.pdo`); one that still cannot be served at NMT start (from the EDS/DCF) disables that PDO and is
reported with EMCY 0x8200 - the other PDOs and the other drives are not affected.
"""
from __future__ import annotations

import logging
from typing import Callable, Optional, Protocol

from .. import cia301 as co
from .. import cia402 as ds
from . import rules
from .comm import CONDITION, FAULT, Emergency, HeartbeatConsumer, HeartbeatProducer, NodeGuard, SyncWindow
from .objects import ObjectStore
from .pdo import PdoChannel, PdoConfig, PdoConfigError
from .state_machine import DeviceStateMachine
from .units import UserUnits

log = logging.getLogger("hexaglide_drivers.mock")

CYCLIC_MODES = (ds.MODE_CSP, ds.MODE_IP)


class AxisPort(Protocol):
    """The axis behind a drive (SI units, motor side of the belt); implemented by MockDriveSet."""

    def x(self) -> float: ...                         # position [m]
    def v(self) -> float: ...                         # velocity [m/s]
    def force(self) -> float: ...                     # drive force [N]
    def reference(self) -> float: ...                 # servo reference now [m]
    def target(self) -> float: ...                    # end of the current segment [m]
    def start_stop(self, kind: str) -> None: ...      # a cia402.STOP_* kind (deceleration from the drive)
    def stop_done(self) -> bool: ...
    def hold(self) -> None: ...                       # reference = position, no feed-forward
    def enabled(self, after_quick_stop: bool) -> None: ...   # brake released (transition 4 / 16)


class DriveFirmware:
    """Firmware of drive ``k`` (node ``node_id``); ``send(cob, data)`` puts a frame on the bus."""

    def __init__(self, k: int, node_id: int, eds: str, inc_per_m: float, enc_offset: float, n_per_pm: float,
                 send: Callable[[int, bytes], None], port: AxisPort, sync_floor: float, clock: Callable[[], float],
                 events: list[str]):
        self.k = k
        self.name = f"slider_{k + 1}"
        self.node_id = node_id
        self.eds = eds
        self.n_per_pm = n_per_pm            # N per per-mille of rated torque
        self.port = port
        self.clock = clock
        self.events = events
        self._send = send
        self.store = ObjectStore(node_id, eds)
        self.units = UserUnits(self.store, inc_per_m, enc_offset)
        self.pdo = PdoConfig(self.store)
        self.nmt = co.NMT_BOOTUP
        self.emcy = Emergency(self.store, self.send, lambda: self.nmt)
        self.heartbeat = HeartbeatProducer(self.store)
        self.guard = NodeGuard(self.store)
        self.consumer = HeartbeatConsumer(self.store)
        self.sync_window = SyncWindow(self.store, sync_floor)
        self.sm = DeviceStateMachine(self._option, port, self._on_transition)
        self.rpdo: list[PdoChannel] = []
        self.tpdo: list[PdoChannel] = []
        self.silent = False                 # injected: no frame in or out
        self.no_heartbeat = False           # injected: heartbeat producer muted
        self.glitch_inc = 0                 # injected: one bad position reading (next SYNC's TPDO)
        self.fault_reason = ""
        self.cw_log: list[int] = []          # every controlword that changed the previous one
        self.listeners: list[Callable[["DriveFirmware", str, str, int], None]] = []   # state transitions
        self.routing_changed: Callable[[], None] = lambda: None   # COB-IDs this drive listens to changed
        self._reset_application()
        st = self.store
        rules.install(st)
        for index in (ds.STATUSWORD, ds.MODES_DISPLAY, ds.POSITION_ACTUAL, ds.VELOCITY_ACTUAL, ds.TORQUE_ACTUAL,
                      ds.FOLLOWING_ERROR_ACTUAL, ds.ERROR_CODE, co.ERROR_REGISTER, ds.CONTROLWORD):
            st.readers[index] = self._live
        st.observers.append(self._on_write)

    # ------------------------------------------------------------------ identity / mechanics
    def fix_objects(self, serial: int, counts_per_rev: int, gear: tuple[int, int], rated_torque_mnm: int,
                    fe_timeout_ms: int) -> None:
        """Values the hardware decides (they survive resets): serial number, encoder, gearbox, motor."""
        st = self.store
        st.fix(co.IDENTITY, 4, serial)
        st.fix(ds.ENCODER_RESOLUTION, 1, counts_per_rev)
        st.fix(ds.ENCODER_RESOLUTION, 2, 1)
        st.fix(ds.GEAR_RATIO, 1, gear[0])
        st.fix(ds.GEAR_RATIO, 2, gear[1])
        st.fix(ds.RATED_TORQUE, 0, rated_torque_mnm)
        st.fix(ds.FOLLOWING_ERROR_TIMEOUT, 0, fe_timeout_ms)

    # ------------------------------------------------------------------ state
    @property
    def state(self) -> str:
        return self.sm.state

    @property
    def error_code(self) -> int:
        return self.emcy.code

    @property
    def cw(self) -> int:
        return self.sm.cw

    @property
    def mode(self) -> int:
        return self.store.get(ds.MODES_OF_OPERATION, 0, 0)

    def _option(self, index: int, default: int) -> int:
        return self.store.get(index, 0, default)

    def _reset_application(self) -> None:
        self.sm.reset()
        self.target = 0                     # 0x607A / 0x60C1:01 as received [user units]
        self.vel_off = 0                    # 0x60B1 [user velocity units]
        self.trq_off = 0                    # 0x60B2 [per mille]
        self.units.home_shift = 0.0
        self.homing_done = self.homing_error = False
        self.limit_active = False
        self.fe_active = False
        self.fe_time = 0.0

    def sync_cob(self) -> int:
        return self.store.get(co.SYNC_COB_ID, 0, co.SYNC_COB_DEFAULT) & co.COB_ID_MASK

    # ------------------------------------------------------------------ frames in
    def send(self, cob: int, data: bytes) -> None:
        if not self.silent:
            self._send(cob, data)

    def on_nmt(self, command: int) -> None:
        if self.silent:
            return
        now = self.clock()
        if command in (co.NMT_RESET_NODE, co.NMT_RESET_COMMUNICATION):
            self.reset(command == co.NMT_RESET_COMMUNICATION)
        elif command == co.NMT_START:
            self._build_pdos()
            self._set_nmt(co.NMT_OPERATIONAL)
        elif command == co.NMT_STOP:
            self._set_nmt(co.NMT_STOPPED)
        elif command == co.NMT_ENTER_PRE_OPERATIONAL:
            self._set_nmt(co.NMT_PRE_OPERATIONAL)
        self.tpdo_events(now)

    def reset(self, communication_only: bool) -> None:
        """NMT reset node / reset communication, then the boot-up message and PRE-OPERATIONAL."""
        self.store.reset(communication_only)
        self.guard.reset()
        self.consumer.reset()
        self.sync_window.disarm()
        self.rpdo, self.tpdo = [], []
        if not communication_only:
            self.emcy.reset()
            self._reset_application()
            self.port.hold()
            self.events.append(f"{self.name}: reset node")
        self.nmt = co.NMT_BOOTUP
        self.send(co.ERROR_CONTROL_BASE + self.node_id, bytes([co.NMT_BOOTUP]))
        self._set_nmt(co.NMT_PRE_OPERATIONAL)
        self.heartbeat.restart(self.clock())
        self.routing_changed()

    def on_sdo(self, data: bytes) -> None:
        if self.silent or self.nmt == co.NMT_STOPPED:
            return
        self.store.node.sdo.on_request(co.SDO_RX_BASE + self.node_id, data, 0.0)

    def on_guard_request(self, now: float) -> None:
        """A node guarding RTR for this node."""
        if self.silent or not self.guard.active:
            return
        lost = self.guard.lost
        self.send(co.ERROR_CONTROL_BASE + self.node_id, self.guard.answer(self.nmt, now))
        if lost:
            self.guard.lost = False
            self._connection_back()

    def on_heartbeat(self, node: int, now: float) -> None:
        """A heartbeat (or boot-up) of another node: the heartbeat consumer."""
        if not self.silent and self.consumer.heartbeat(node, now):
            self._connection_back()

    def on_rpdo(self, ch: PdoChannel, data: bytes, now: float) -> None:
        if self.silent or self.nmt != co.NMT_OPERATIONAL or not ch.valid:
            return
        if len(data) < ch.size:
            self.emcy.raise_error(co.EMCY_PDO_LENGTH, CONDITION)     # not processed
            return
        if len(data) > ch.size:
            self.emcy.raise_error(co.EMCY_PDO_LENGTH_EXCEEDED, CONDITION)   # processed with its first bytes
        else:
            self.emcy.clear(co.EMCY_PDO_LENGTH)
            self.emcy.clear(co.EMCY_PDO_LENGTH_EXCEEDED)
        if ch.synchronous:
            ch.data = bytes(data[:ch.size])
        else:
            self._apply_rpdo(ch, data, now)              # asynchronous (254 / 255): acts on reception
            self.tpdo_events(now)

    # ------------------------------------------------------------------ SYNC (called by the drive set)
    def sync_tpdos(self) -> None:
        """Synchronous TPDOs due at this SYNC (types 1..240: every n-th; type 0: when the data changed)."""
        if self.silent or self.nmt != co.NMT_OPERATIONAL:
            return
        for ch in self.tpdo:
            if not ch.valid or not ch.synchronous:
                continue
            data = self._encode(ch)
            if ch.trans_type == co.TRANS_SYNC_ACYCLIC:
                due = data != ch.last_sent
            else:
                ch.sync_count += 1
                due = ch.sync_count >= ch.trans_type
            if due:
                ch.sync_count = 0
                self._transmit(ch, data, self.clock())
        self.glitch_inc = 0

    def sync_latch(self, now: float) -> None:
        """Apply the synchronous RPDOs received before this SYNC, then the SYNC window."""
        if self.silent:
            return
        if self.nmt == co.NMT_OPERATIONAL:
            for ch in self.rpdo:
                if ch.valid and ch.synchronous and ch.data is not None:
                    data, ch.data = ch.data, None
                    self._apply_rpdo(ch, data, now)
        cyclic = self.state == ds.OPERATION_ENABLED and self.mode in CYCLIC_MODES
        if self.nmt != co.NMT_STOPPED and self.sync_window.sync(now, cyclic):
            self._connection_back(ds.EMCY_SYNC_LOST)
        self.sm.poll(now, True)

    # ------------------------------------------------------------------ timer (every few ms)
    def tick(self, now: float) -> None:
        if self.silent:
            return
        if not self.no_heartbeat and self.heartbeat.due(now):
            self.send(co.ERROR_CONTROL_BASE + self.node_id, bytes([self.nmt]))
        if self.guard.expired(now):
            self._connection_lost("life guarding", co.EMCY_LIFE_GUARD_HEARTBEAT, now)
        for node in self.consumer.expired(now):
            self._connection_lost(f"heartbeat of node {node}", co.EMCY_LIFE_GUARD_HEARTBEAT, now)
        if self.sync_window.expired(now):
            self._connection_lost("SYNC", ds.EMCY_SYNC_LOST, now)
        self.sm.poll(now, False)
        self.tpdo_events(now)

    def tpdo_events(self, now: float) -> None:
        """Event-driven TPDOs (254 / 255): on a change of their data (after the inhibit time) or their timer."""
        if self.silent or self.nmt != co.NMT_OPERATIONAL:
            return
        for ch in self.tpdo:
            if not ch.valid or ch.synchronous:
                continue
            data = self._encode(ch)
            since = now - ch.last_time
            if (data != ch.last_sent and since >= ch.inhibit) or (ch.event_timer > 0 and since >= ch.event_timer):
                self._transmit(ch, data, now)

    # ------------------------------------------------------------------ faults and lost connections
    def fault(self, code: int, reason: str) -> None:
        """An internal fault: EMCY + FAULT REACTION ACTIVE (0x605E) -> FAULT."""
        self.emcy.raise_error(code, FAULT)
        if self.sm.fault(self.clock()):
            self.fault_reason = reason
            log.warning("%s: FAULT 0x%04X %s", self.name, code, reason)

    def _connection_lost(self, what: str, code: int, now: float) -> None:
        self.emcy.raise_error(code, CONDITION)
        reaction = self.sm.abort_connection(now)
        self.events.append(f"{self.name}: {what} lost -> {reaction} (0x6007)")
        log.warning("%s: %s lost -> %s", self.name, what, reaction)

    def _connection_back(self, code: int = co.EMCY_LIFE_GUARD_HEARTBEAT) -> None:
        """A lost connection is back: its error clears once no other monitor reports the same code."""
        if code == co.EMCY_LIFE_GUARD_HEARTBEAT and (self.guard.lost or self.consumer.lost):
            return
        self.emcy.clear(code)

    # ------------------------------------------------------------------ internals
    def _set_nmt(self, state: int) -> None:
        if state != self.nmt:
            self.nmt = state
            self.store.node.nmt._state = state
            self.heartbeat.state_changed()

    def _build_pdos(self) -> None:
        rx, tx = [], []
        channels = [(True, n) for n in range(self.pdo.rpdo_count)] + [(False, n) for n in range(self.pdo.tpdo_count)]
        for is_rx, n in channels:
            try:
                ch = self.pdo.channel(is_rx, n)
            except PdoConfigError as e:
                self.emcy.raise_error(co.EMCY_PROTOCOL, CONDITION)
                self.events.append(f"{self.name}: {e} - PDO disabled, EMCY 0x8200")
                log.error("%s: %s", self.name, e)
                continue
            (rx if is_rx else tx).append(ch)
        self.rpdo, self.tpdo = rx, tx
        self.routing_changed()
        self.events.append(f"{self.name}: PDOs " + ", ".join(
            f"{c.label()} {[hex(e[0]) for e in c.entries]}" for c in rx + tx if c.valid))

    def _encode(self, ch: PdoChannel) -> bytes:
        return ch.encode([self.value(i, s) for (i, s) in ch.keys])

    def _transmit(self, ch: PdoChannel, data: bytes, now: float) -> None:
        ch.last_sent = data
        ch.last_time = now
        self.send(ch.cob_id, data)

    def _apply_rpdo(self, ch: PdoChannel, data: bytes, now: float) -> None:
        cw = None
        for (index, sub), v in zip(ch.keys, ch.codec.unpack_from(data)):
            if index == ds.CONTROLWORD:
                cw = v
            else:
                self._write_live(index, sub, v)
        if cw is not None:
            self._controlword(cw, now)

    def value(self, index: int, sub: int = 0) -> int:
        """The value of an object now (live firmware value or stored parameter)."""
        if index in self.store.readers:
            v = self._live(index, sub)
            if v is not None:
                return v
        return self.store.get(index, sub, 0)

    def _live(self, index: int, sub: int) -> Optional[int]:
        p = self.port
        if index == ds.STATUSWORD:
            return self.statusword()
        if index == ds.CONTROLWORD:
            return self.sm.cw
        if index == ds.MODES_DISPLAY:
            return self.mode
        u = self.units
        if index == ds.POSITION_ACTUAL:
            return int(round(u.position(p.x()) + self.glitch_inc / u.factors()[0]))
        if index == ds.VELOCITY_ACTUAL:
            return int(round(u.velocity(p.v())))
        if index == ds.TORQUE_ACTUAL:
            return int(max(-32768, min(32767, round(p.force() / self.n_per_pm))))
        if index == ds.FOLLOWING_ERROR_ACTUAL:
            return int(round(u.difference(p.reference() - p.x())))
        if index == ds.ERROR_CODE:
            return self.emcy.code
        if index == co.ERROR_REGISTER:
            return self.emcy.register
        return None

    def _write_live(self, index: int, sub: int, v: int) -> None:
        if index in (ds.TARGET_POSITION, ds.IP_DATA):
            self.target = v
        elif index == ds.VELOCITY_OFFSET:
            self.vel_off = v
        elif index == ds.TORQUE_OFFSET:
            self.trq_off = v
        elif index == ds.MODES_OF_OPERATION:
            if not rules.mode_supported(self.store, v):
                return
            self.store.set(index, sub, v)
            self._mode_changed()
        elif self.store.has(index, sub):
            self.store.set(index, sub, v)

    def _on_write(self, index: int, sub: int, value) -> None:
        """An SDO write was accepted."""
        now = self.clock()
        if index == ds.CONTROLWORD:
            self._controlword(int(value), now)
        elif index in (ds.TARGET_POSITION, ds.IP_DATA, ds.VELOCITY_OFFSET, ds.TORQUE_OFFSET):
            self._write_live(index, sub, int(value))
        elif index == ds.MODES_OF_OPERATION:
            self._mode_changed()
        elif index == co.PRODUCER_HEARTBEAT:
            self.heartbeat.restart(now)
        elif index == co.SYNC_COB_ID:
            self.routing_changed()
        elif co.RPDO_COMM <= index < co.TPDO_MAP + co.PDO_BLOCK and self.nmt == co.NMT_OPERATIONAL:
            self._build_pdos()                          # a PDO (re)enabled while OPERATIONAL acts at once
        self.tpdo_events(now)

    def _mode_changed(self) -> None:
        if self.state == ds.OPERATION_ENABLED:
            self.port.hold()
        self.homing_done = self.homing_error = False

    def _controlword(self, cw: int, now: float) -> None:
        prev = self.sm.cw
        if cw != prev:
            self.cw_log.append(cw)
        self.sm.controlword(cw, now)
        if (self.state == ds.OPERATION_ENABLED and self.mode == ds.MODE_HOMING and cw & ds.CW_BIT4
                and not prev & ds.CW_BIT4):
            self._home()

    def _home(self) -> None:
        method = self.store.get(ds.HOMING_METHOD, 0, 0)
        if method not in rules.SUPPORTED_HOMING:
            self.homing_error = True
            return
        u = self.units
        raw = self.port.x() * u.inc_per_m + u.enc_offset
        u.home_shift = self.store.get(ds.HOME_OFFSET, 0, 0) * u.factors()[0] - raw
        self.port.hold()
        self.homing_done = True
        self.events.append(f"{self.name}: homed (method {method}), position = home offset")

    def _on_transition(self, old: str, new: str, number: int) -> None:
        if number == 15:
            self.emcy.clear_faults()
            self.fault_reason = ""
        if new == ds.OPERATION_ENABLED:
            self.sync_window.disarm()
            self.emcy.clear(ds.EMCY_SYNC_LOST)          # re-enabled: a SYNC loss is acknowledged
            self.fe_time = 0.0
            self.port.enabled(after_quick_stop=number == 16)
        elif new not in ds.POWERED_STATES:
            self.sync_window.disarm()
            self.port.hold()
        self.events.append(f"{self.name}: {old} -> {new} ({number})")
        for listener in self.listeners:
            listener(self, old, new, number)

    def statusword(self) -> int:
        s = self.state
        sw = ds.STATE_BITS.get(s, 0) | ds.SW_REMOTE
        if s in (ds.READY, ds.SWITCHED_ON, ds.OPERATION_ENABLED, ds.QUICK_STOP_ACTIVE):
            sw |= ds.SW_VOLTAGE_ENABLED
        if self.emcy.errors and s not in (ds.FAULT, ds.FAULT_REACTION):
            sw |= ds.SW_WARNING
        if self.limit_active:
            sw |= ds.SW_INTERNAL_LIMIT
        p = self.port
        if s == ds.OPERATION_ENABLED:
            mode = self.mode
            if mode == ds.MODE_HOMING:
                sw |= (ds.SW_OP_SPECIFIC_12 | ds.SW_TARGET_REACHED) if self.homing_done else 0
                sw |= ds.SW_OP_SPECIFIC_13 if self.homing_error else 0
            elif mode == ds.MODE_CSP:
                sw |= ds.SW_OP_SPECIFIC_12 | (ds.SW_OP_SPECIFIC_13 if self.fe_active else 0)
            elif mode == ds.MODE_IP and self.sm.cw & ds.CW_BIT4:
                sw |= ds.SW_OP_SPECIFIC_12
            window = self.units.length_m(self.store.get(ds.FOLLOWING_ERROR_WINDOW, 0, 0))
            if abs(p.target() - p.x()) < window / 10 + 1.0 / abs(self.units.inc_per_m):
                sw |= ds.SW_TARGET_REACHED
        elif s == ds.QUICK_STOP_ACTIVE and abs(p.v()) < 1e-3:
            sw |= ds.SW_TARGET_REACHED
        return sw
