"""Six mock CiA 402 servo drives on a CAN bus (canopen LocalNode each) driving the coupled slider plant.

Per drive: NMT slave with boot-up, own heartbeat producer timer (0x1017; python-can-remote's periodic tasks are
broken, FIELD_NOTES), SDO server on the EDS object dictionary, RPDO/TPDO following the mapping the master wrote
(read back from the node's object dictionary at NMT start, nothing hard-coded), SYNC-driven update, CiA 402 state
machine with quick stop and fault, modes CSP (8), IP (7) and homing (6, methods 35/37), software limits,
following-error fault, heartbeat consumer of the master (0x1016) and SYNC watchdog (quick stop when either stops).

Timing on each SYNC: (1) the plant has already been integrated up to this SYNC (catch up if the SYNC is late),
(2) TPDOs go out with that state, (3) the RPDOs received before this SYNC are latched (controlword, targets,
offsets), (4) the plant is integrated one interpolation period ahead. So a TPDO always reports the state after the
previous period's integration. Everything runs under one lock in the bus notifier thread; a timer thread sends
heartbeats, runs the watchdogs and keeps the plant running when no SYNC arrives.
"""
from __future__ import annotations

import logging
import math
import os
import struct
import threading
import time
from typing import Callable, Optional

import can
import canopen
import numpy as np
from canopen.sdo import SdoAbortedError

from . import cia402 as ds
from .config import DriveConfig, eds_path
from .plant import PlantError, PlantParams, SliderPlant
from .transport import open_bus

log = logging.getLogger("hexaglide_drivers.mock")

NMT_BOOT, NMT_STOPPED, NMT_OPERATIONAL, NMT_PREOP = 0x00, 0x04, 0x05, 0x7F
SUPPORTED_HOMING = (35, 37)
ABORT_VALUE_RANGE = 0x06090030
ABORT_NOT_NOW = 0x08000022      # data cannot be transferred because of the present device state

# objects whose value lives in the drive, not in the object dictionary store
_LIVE = {(0x6040, 0), (0x6041, 0), (0x6061, 0), (0x6064, 0), (0x606C, 0), (0x6077, 0), (0x607A, 0), (0x60B1, 0),
         (0x60B2, 0), (0x60C1, 1), (0x60F4, 0), (0x603F, 0), (0x1001, 0), (0x6060, 0)}

FAULT_KINDS = ("emcy", "overcurrent", "glitch", "silent", "stop_heartbeat", "clear")
TIMER_TICK = 0.005              # [s] watchdogs and free-running plant


class MockDrive:
    """Firmware state of one drive (the plant state lives in the shared SliderPlant)."""

    def __init__(self, k: int, node: canopen.LocalNode):
        self.k = k
        self.node = node
        self.name = f"slider_{k + 1}"
        self.reset_application()

    def reset_application(self) -> None:
        self.state = ds.SWITCH_ON_DISABLED
        self.nmt = NMT_PREOP
        self.cw = 0
        self.mode = 0
        self.target_inc = 0            # 0x607A / 0x60C1:01 as received
        self.vel_off_inc = 0
        self.trq_off_pm = 0
        self.error_code = 0
        self.error_register = 0
        self.home_shift = 0
        self.homing_done = False
        self.homing_error = False
        self.limit_active = False
        self.fe_time = 0.0
        self.fe_active = False
        self.glitch_inc = 0
        self.silent = False
        self.no_heartbeat = False
        self.next_hb = 0.0
        self.master_hb_time: Optional[float] = None
        self.sync_armed = False
        self.rpdo_codecs: list[tuple[int, struct.Struct, list[tuple[int, int]]]] = []
        self.tpdo_codecs: list[tuple[canopen.pdo.PdoMap, struct.Struct, list[tuple[int, int]], int]] = []
        self.fault_reason = ""
        self.pcache: dict[tuple[int, int], int] = {}
        self.rpdo_subs: list[tuple[int, Callable]] = []
        self.rpdo_data: dict[int, bytes] = {}


class MockDriveSet:
    """The six mock drives and their plant on one bus. ``start()`` announces them (boot-up)."""

    def __init__(self, cfg: DriveConfig, robot=None, aero: Optional[Callable] = None,
                 bus: can.BusABC | None = None, rt_priority: int = 0):
        self.cfg = cfg
        self.rt_priority = rt_priority      # >0: SCHED_FIFO for the thread that serves the bus
        self.sync_hook: Optional[Callable[[], None]] = None   # called after every SYNC (firmware thread)
        self.tick_hook: Optional[Callable[[], None]] = None   # called every TIMER_TICK (firmware thread)
        self.bus_error = ""
        self.n = cfg.n
        self.params = PlantParams.from_config(cfg)
        if robot is None:
            from hexaglide_kinematics import load_robot
            robot = load_robot(self.params.robot_config)
        self.robot = robot
        self.plant = SliderPlant(self.params, robot, aero)
        sc = cfg.scaling
        self.inc_per_m = sc.inc_per_m
        self.n_per_pm = sc.newton_per_permille
        self.enc_offset = self.params.encoder_offset
        self.lock = threading.RLock()
        self.network = canopen.Network(bus)
        eds = str(eds_path())
        self.drives: list[MockDrive] = []
        for nid in cfg.node_ids:
            node = canopen.LocalNode(nid, eds)
            self.network.add_node(node)
            # canopen's NmtSlave would start a python-can periodic heartbeat on 0x1017 writes (broken on the
            # remote hub): heartbeats come from our timer instead.
            node._write_callbacks.remove(node.nmt.on_write)
            d = MockDrive(len(self.drives), node)
            node.add_read_callback(self._make_read_cb(d))
            node.add_write_callback(self._make_write_cb(d))
            self.drives.append(d)
        self.cw_log: list[tuple[int, int, int]] = []   # (sync count, axis, controlword) when a command changed
        self.sync_count = 0
        self.last_sync: Optional[float] = None
        self.plant_wall = time.monotonic()         # wall time up to which the plant is integrated
        self.plant_error: Optional[str] = None
        self.quick_stop_sync: dict[int, int] = {}  # axis -> SYNC count at which it entered QUICK STOP ACTIVE
        self.events: list[str] = []
        self.overruns = 0                          # SYNCs at which the plant could not keep up with wall time
        self.time_dropped = 0.0                    # simulated time dropped by those overruns [s]
        n = self.n
        self._ref_a = self.plant.xm.copy()          # reference segment start / end [m, motor side]
        self._ref_b = self.plant.xm.copy()
        self._ref_t0 = 0.0                          # plant time of the segment start
        self._ref_T = cfg.cycle_period
        self._qs_v = np.zeros(n)                    # quick-stop ramp: start velocity, start position, start time
        self._qs_x = np.zeros(n)
        self._qs_t = np.zeros(n)
        self._v_off = np.zeros(n)
        self._f_off = np.zeros(n)
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._connected = False
        self._bus = bus
        self._own_bus = False

    # ------------------------------------------------------------------ unit helpers (motor side, metres)
    def _inc(self, k: int, x: float) -> int:
        return int(round(x * self.inc_per_m[k] + self.enc_offset[k] + self.drives[k].home_shift))

    def _m(self, k: int, inc: int) -> float:
        return (inc - self.enc_offset[k] - self.drives[k].home_shift) / self.inc_per_m[k]

    def _param(self, d: MockDrive, index: int, sub: int = 0) -> int:
        """A configuration object of drive ``d`` (cached; the cache follows SDO writes and resets)."""
        key = (index, sub)
        v = d.pcache.get(key)
        if v is None:
            try:
                obj = d.node.object_dictionary[index]
                var = d.node.sdo[index] if isinstance(obj, canopen.objectdictionary.ODVariable) else d.node.sdo[index][sub]
                v = int(var.raw)
            except Exception:  # noqa: BLE001
                v = 0
            d.pcache[key] = v
        return v

    # ------------------------------------------------------------------ lifecycle
    def start(self, thread: bool = True) -> None:
        """Open the bus, announce the drives (boot-up) and, with ``thread``, serve the bus from a thread.

        Without ``thread`` the caller serves the bus itself with :meth:`serve` (the mock's own process).
        """
        if self._bus is None:
            self._bus = open_bus(self.cfg.bus)
            self._own_bus = True
        self.network.bus = self._bus
        self._connected = True
        self.network.subscribe(0x080, self._on_sync)
        self.network.subscribe(0x000, self._on_nmt)
        self.network.subscribe(0x700 + self.cfg.master_node_id, self._on_master_hb)
        for d in self.drives:
            self._apply_plant_params(d)
        self.plant_wall = time.monotonic()
        for d in self.drives:
            self._bootup(d)
        if thread:
            self._thread = threading.Thread(target=self.serve, name="mock-drives", daemon=True)
            self._thread.start()
        log.info("mock drives up: nodes %s on %s", self.cfg.node_ids, self.cfg.bus.describe())

    def serve(self) -> None:
        """The drives' firmware loop until :meth:`stop`: one thread receives every frame, answers SYNC, SDO and
        NMT, sends the heartbeats and runs the watchdogs. Nothing else in the process touches the bus."""
        if self.rt_priority > 0:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.rt_priority))
                log.info("mock drives thread runs SCHED_FIFO priority %d", self.rt_priority)
            except (OSError, AttributeError) as e:
                log.warning("SCHED_FIFO not available (%s)", e)
        bus, notify = self._bus, self.network.notify
        next_tick = time.monotonic()
        while not self._stop.is_set():
            wait = min(next_tick, self._next_heartbeat()) - time.monotonic()
            try:
                msg = bus.recv(max(0.0, wait))
                while msg is not None:
                    if not (msg.is_error_frame or msg.is_remote_frame):
                        try:
                            notify(msg.arbitration_id, msg.data, msg.timestamp)
                        except Exception as e:  # noqa: BLE001 - a bad frame must not stop the drives
                            log.error("frame 0x%X: %s", msg.arbitration_id, e)
                    msg = bus.recv(0.0)
            except (can.CanError, OSError) as e:
                if self._stop.is_set():
                    break
                self.bus_error = str(e)
                time.sleep(0.01)
            now = time.monotonic()
            self._heartbeats(now)
            if now >= next_tick:
                self._timer_tick(now)
                if self.tick_hook is not None:
                    self.tick_hook()
                next_tick = max(next_tick + TIMER_TICK, now)

    def request_stop(self) -> None:
        """Make :meth:`serve` return (from any thread or a signal handler)."""
        self._stop.set()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        if self._connected and self._own_bus:
            try:
                self._bus.shutdown()
            except Exception:  # noqa: BLE001
                pass
        self._connected = False

    def _send(self, d: MockDrive, cob: int, data: bytes) -> None:
        if d.silent:
            return
        try:
            self.network.send_message(cob, data)
        except Exception as e:  # noqa: BLE001
            log.debug("send 0x%X failed: %s", cob, e)

    def _bootup(self, d: MockDrive) -> None:
        d.nmt = NMT_BOOT
        d.node.nmt._state = NMT_BOOT
        self._send(d, 0x700 + d.node.id, bytes([0]))
        d.nmt = NMT_PREOP
        d.node.nmt._state = NMT_PREOP
        d.next_hb = time.monotonic()

    def _apply_plant_params(self, d: MockDrive) -> None:
        """Objects describing the mechanics (read-only for the master): encoder resolution, feed, rated torque."""
        sc = self.cfg.scaling
        k = d.k
        store = d.node.data_store
        od = d.node.object_dictionary
        store.setdefault(0x608F, {})[1] = od[0x608F][1].encode_raw(int(sc.counts_per_rev[k]))
        store.setdefault(0x6092, {})[1] = od[0x6092][1].encode_raw(int(round(sc.feed_constant[k] * 1e6)))
        store.setdefault(0x6076, {})[0] = od[0x6076].encode_raw(int(round(sc.rated_torque[k] * 1000)))
        store.setdefault(0x6066, {})[0] = od[0x6066].encode_raw(int(round(self.params.following_error_timeout * 1000)))

    # ------------------------------------------------------------------ SDO hooks
    def _make_read_cb(self, d: MockDrive):
        def cb(index, subindex, od):
            if (index, subindex) not in _LIVE:
                return None
            with self.lock:
                return self._live_value(d, index, subindex)
        return cb

    def _live_value(self, d: MockDrive, index: int, sub: int) -> int:
        k = d.k
        if index == 0x6041:
            return self._statusword(d)
        if index == 0x6040:
            return d.cw
        if index in (0x6060, 0x6061):
            return d.mode
        if index == 0x6064:
            return self._inc(k, self.plant.xm[k]) + d.glitch_inc
        if index == 0x606C:
            return int(round(self.plant.vm[k] * self.inc_per_m[k]))
        if index == 0x6077:
            return int(max(-32768, min(32767, round(self.plant.force[k] / self.n_per_pm[k]))))
        if index in (0x607A, 0x60C1):
            return d.target_inc
        if index == 0x60B1:
            return d.vel_off_inc
        if index == 0x60B2:
            return d.trq_off_pm
        if index == 0x60F4:
            return int(round((self._ref_now(k) - self.plant.xm[k]) * self.inc_per_m[k]))
        if index == 0x603F:
            return d.error_code
        if index == 0x1001:
            return d.error_register
        return 0

    def _make_write_cb(self, d: MockDrive):
        def cb(index, subindex, od, data):
            if d.silent:
                raise SdoAbortedError(ABORT_NOT_NOW)
            value = od.decode_raw(data)
            with self.lock:
                if isinstance(value, int):
                    d.pcache[(index, subindex)] = value
                if index == 0x6060:
                    if value not in (0, ds.MODE_HOMING, ds.MODE_IP, ds.MODE_CSP):
                        raise SdoAbortedError(ABORT_VALUE_RANGE)
                    if d.state == ds.OPERATION_ENABLED and value != d.mode:
                        self._hold_here(d)
                    d.mode = value
                    d.homing_done = d.homing_error = False
                elif index == 0x6098 and value not in SUPPORTED_HOMING:
                    raise SdoAbortedError(ABORT_VALUE_RANGE)
                elif index == 0x6040:
                    self._controlword(d, value)
                elif index in (0x607A, 0x60C1):
                    d.target_inc = value
                elif index == 0x60B1:
                    d.vel_off_inc = value
                elif index == 0x60B2:
                    d.trq_off_pm = value
                elif 0x1400 <= index <= 0x1BFF and d.nmt == NMT_OPERATIONAL:
                    pass   # CiA 301 allows remapping only with the PDO disabled; re-read at the next NMT start
        return cb

    # ------------------------------------------------------------------ NMT
    def _on_nmt(self, can_id, data, timestamp):
        if len(data) < 2:
            return
        cmd, nid = data[0], data[1]
        with self.lock:
            for d in self.drives:
                if nid not in (0, d.node.id) or d.silent:
                    continue
                if cmd in (0x81, 0x82):                     # reset node / reset communication
                    if cmd == 0x81:
                        self._reset_node(d)
                    else:
                        for idx in [i for i in d.node.data_store if 0x1000 <= i <= 0x1FFF]:
                            del d.node.data_store[idx]
                        d.pcache = {key: v for key, v in d.pcache.items() if not 0x1000 <= key[0] <= 0x1FFF}
                        d.rpdo_codecs, d.tpdo_codecs = [], []
                    self._bootup(d)
                elif cmd == 0x01:
                    self._load_pdo_mapping(d)
                    d.nmt = NMT_OPERATIONAL
                elif cmd == 0x02:
                    d.nmt = NMT_STOPPED
                elif cmd == 0x80:
                    d.nmt = NMT_PREOP
                d.node.nmt._state = d.nmt

    def _reset_node(self, d: MockDrive) -> None:
        k = d.k
        d.node.data_store.clear()
        for cob, cb in d.rpdo_subs:
            try:
                self.network.unsubscribe(cob, cb)
            except (KeyError, ValueError):
                pass
        silent = d.silent
        d.reset_application()       # also clears the parameter cache and the homing shift
        d.silent = silent
        self._apply_plant_params(d)
        self._hold_here(d)
        self.plant.integ[k] = 0.0
        self.events.append(f"{d.name}: reset node")

    def _load_pdo_mapping(self, d: MockDrive) -> None:
        """Build RPDO/TPDO codecs from the mapping in the node's object dictionary (as written by the master)."""
        node = d.node
        for cob, cb in d.rpdo_subs:
            try:
                self.network.unsubscribe(cob, cb)
            except (KeyError, ValueError):
                pass
        d.rpdo_subs = []
        node.rpdo.read()
        node.tpdo.read()
        for m in list(node.rpdo.map.values()) + list(node.tpdo.map.values()):
            if m.enabled and m.cob_id in self.network.subscribers and m.on_message in self.network.subscribers[m.cob_id]:
                self.network.unsubscribe(m.cob_id, m.on_message)
        d.rpdo_codecs, d.tpdo_codecs = [], []
        d.rpdo_data = {}
        for m in node.rpdo.map.values():
            if not m.enabled or not m.map:
                continue
            st, keys = self._codec(m)
            cob = m.cob_id
            d.rpdo_codecs.append((cob, st, keys))
            cb = self._make_rpdo_cb(d, cob)
            d.rpdo_subs.append((cob, cb))
            self.network.subscribe(cob, cb)
        for m in node.tpdo.map.values():
            if not m.enabled or not m.map:
                continue
            st, keys = self._codec(m)
            tt = m.trans_type if m.trans_type is not None else 255
            d.tpdo_codecs.append((m, st, keys, tt))
        self.events.append(f"{d.name}: PDO mapping loaded: RPDO {[[hex(i) for i, _ in c[2]] for c in d.rpdo_codecs]} "
                           f"TPDO {[[hex(i) for i, _ in c[2]] for c in d.tpdo_codecs]}")

    @staticmethod
    def _codec(m) -> tuple[struct.Struct, list[tuple[int, int]]]:
        fmt, keys = "<", []
        for var in m.map:
            if var.length % 8 or var.offset % 8 or var.length != len(var.od):
                raise ValueError(f"PDO 0x{m.cob_id:X}: only byte-aligned full-length objects are supported")
            fmt += var.od.STRUCT_TYPES[var.od.data_type].format[-1]
            keys.append((var.index, var.subindex if isinstance(var.subindex, int) else 0))
        return struct.Struct(fmt), keys

    def _make_rpdo_cb(self, d: MockDrive, cob: int):
        def cb(can_id, data, timestamp):
            if not d.silent:
                d.rpdo_data[cob] = bytes(data)
        return cb

    # ------------------------------------------------------------------ master heartbeat
    def _on_master_hb(self, can_id, data, timestamp):
        now = time.monotonic()
        for d in self.drives:
            if not d.silent:
                d.master_hb_time = now

    # ------------------------------------------------------------------ CiA 402 state machine
    def _statusword(self, d: MockDrive) -> int:
        sw = ds.STATE_BITS.get(d.state, 0) | ds.SW_REMOTE
        if d.state in (ds.READY, ds.SWITCHED_ON, ds.OPERATION_ENABLED, ds.QUICK_STOP_ACTIVE):
            sw |= ds.SW_VOLTAGE_ENABLED
        if d.state != ds.QUICK_STOP_ACTIVE and d.state not in (ds.FAULT, ds.FAULT_REACTION, ds.NOT_READY):
            sw |= 0x0020 if d.state in (ds.READY, ds.SWITCHED_ON, ds.OPERATION_ENABLED) else 0
        if d.limit_active:
            sw |= ds.SW_INTERNAL_LIMIT
        k = d.k
        if d.state == ds.OPERATION_ENABLED:
            if d.mode == ds.MODE_HOMING:
                if d.homing_done:
                    sw |= ds.SW_OP_SPECIFIC_12 | ds.SW_TARGET_REACHED
                if d.homing_error:
                    sw |= ds.SW_OP_SPECIFIC_13
            elif d.mode == ds.MODE_CSP:
                sw |= ds.SW_OP_SPECIFIC_12                     # drive follows the command value
                if d.fe_active:
                    sw |= ds.SW_OP_SPECIFIC_13
            elif d.mode == ds.MODE_IP and d.cw & ds.CW_BIT4:
                sw |= ds.SW_OP_SPECIFIC_12                     # ip mode active
            if abs(self._ref_b[k] - self.plant.xm[k]) * abs(self.inc_per_m[k]) < self._param(d, 0x6065) / 10 + 1:
                sw |= ds.SW_TARGET_REACHED
        elif d.state == ds.QUICK_STOP_ACTIVE and abs(self.plant.vm[k]) < 1e-3:
            sw |= ds.SW_TARGET_REACHED
        return sw

    def _hold_here(self, d: MockDrive) -> None:
        k = d.k
        x = self.plant.xm[k]
        self._ref_a[k] = self._ref_b[k] = x
        self._qs_v[k] = 0.0
        self._v_off[k] = self._f_off[k] = 0.0
        d.target_inc = self._inc(k, x)

    def _enter(self, d: MockDrive, state: str) -> None:
        k = d.k
        old = d.state
        if state == old:
            return
        if state == ds.OPERATION_ENABLED and old != ds.QUICK_STOP_ACTIVE:
            self._hold_here(d)
            # brake release with load compensation: the current loop starts at the belt force
            self.plant.integ[k] = self.params.k_belt[k] * (self.plant.xm[k] - self.plant.lam[k])
            d.sync_armed = False
            d.fe_time = 0.0
        if state == ds.OPERATION_ENABLED and old == ds.QUICK_STOP_ACTIVE:
            self._hold_here(d)
        if state == ds.QUICK_STOP_ACTIVE:
            self._qs_x[k] = self._ref_now(k)
            self._qs_v[k] = self._ref_vel(k)
            self._qs_t[k] = self.plant.t
            self._v_off[k] = self._f_off[k] = 0.0
            self.quick_stop_sync[k] = self.sync_count
        if state not in (ds.OPERATION_ENABLED, ds.QUICK_STOP_ACTIVE):
            self._hold_here(d)
        d.state = state
        self.events.append(f"{d.name}: {old} -> {state} (SYNC {self.sync_count})")

    def _controlword(self, d: MockDrive, cw: int) -> None:
        prev = d.cw
        d.cw = cw
        if cw != prev:
            self.cw_log.append((self.sync_count, d.k, cw))
        s = d.state
        if s == ds.FAULT:
            if cw & 0x80 and not prev & 0x80:
                d.error_code = 0
                d.error_register = 0
                d.fault_reason = ""
                self._emcy(d, 0x0000, 0)                         # error reset
                self._enter(d, ds.SWITCH_ON_DISABLED)
            return
        if s in (ds.FAULT_REACTION, ds.NOT_READY):
            return
        cmd = ds.command_of(cw)
        if s == ds.SWITCH_ON_DISABLED:
            if cmd == "shutdown":
                self._enter(d, ds.READY)
        elif s == ds.READY:
            if cmd == "switch_on":
                self._enter(d, ds.SWITCHED_ON)
            elif cmd == "enable_operation":
                self._enter(d, ds.SWITCHED_ON)
                self._enter(d, ds.OPERATION_ENABLED)
            elif cmd in ("disable_voltage", "quick_stop"):
                self._enter(d, ds.SWITCH_ON_DISABLED)
        elif s == ds.SWITCHED_ON:
            if cmd == "enable_operation":
                self._enter(d, ds.OPERATION_ENABLED)
            elif cmd == "shutdown":
                self._enter(d, ds.READY)
            elif cmd in ("disable_voltage", "quick_stop"):
                self._enter(d, ds.SWITCH_ON_DISABLED)
        elif s == ds.OPERATION_ENABLED:
            if cmd == "quick_stop":
                self._enter(d, ds.QUICK_STOP_ACTIVE)
            elif cmd == "switch_on":
                self._enter(d, ds.SWITCHED_ON)
            elif cmd == "shutdown":
                self._enter(d, ds.READY)
            elif cmd == "disable_voltage":
                self._enter(d, ds.SWITCH_ON_DISABLED)
            elif d.mode == ds.MODE_HOMING and cw & ds.CW_BIT4 and not prev & ds.CW_BIT4:
                self._do_homing(d)
        elif s == ds.QUICK_STOP_ACTIVE:
            qso = self._param(d, 0x605A)
            if cmd == "enable_operation" and 5 <= qso <= 8:
                self._enter(d, ds.OPERATION_ENABLED)
            elif cmd == "disable_voltage":
                self._enter(d, ds.SWITCH_ON_DISABLED)

    def _do_homing(self, d: MockDrive) -> None:
        method = self._param(d, 0x6098)
        if method not in SUPPORTED_HOMING:
            d.homing_error = True
            return
        k = d.k
        raw = int(round(self.plant.xm[k] * self.inc_per_m[k] + self.enc_offset[k]))
        d.home_shift = self._param(d, 0x607C) - raw
        self._hold_here(d)
        d.homing_done = True
        self.events.append(f"{d.name}: homed (method {method}), position = home offset")

    def _fault(self, d: MockDrive, code: int, reason: str) -> None:
        if d.state in (ds.FAULT, ds.FAULT_REACTION):
            return
        d.error_code = code
        reg = 0x01 | (0x02 if code >> 12 == 2 else 0) | (0x10 if code >> 8 in (0x81, 0x87) else 0)
        d.error_register = reg
        d.fault_reason = reason
        self._emcy(d, code, reg)
        self._enter(d, ds.FAULT)
        log.warning("%s: FAULT 0x%04X %s", d.name, code, reason)

    def _emcy(self, d: MockDrive, code: int, reg: int) -> None:
        if d.silent:
            return
        try:
            d.node.emcy.send(code, reg)
        except Exception as e:  # noqa: BLE001
            log.debug("EMCY send failed: %s", e)

    def _quick_stop_self(self, d: MockDrive, code: int, reason: str) -> None:
        """Drive-initiated quick stop (communication loss): EMCY + QUICK STOP ACTIVE."""
        if d.state == ds.OPERATION_ENABLED:
            self._emcy(d, code, 0x11)
            d.error_code = code
            self._enter(d, ds.QUICK_STOP_ACTIVE)
            self.events.append(f"{d.name}: quick stop: {reason}")
            log.warning("%s: quick stop: %s", d.name, reason)

    # ------------------------------------------------------------------ reference generation
    def _ref_now(self, k: int) -> float:
        return float(self._ref_at(np.array([self.plant.t]))[0][0, k])

    def _ref_vel(self, k: int) -> float:
        return (self._ref_b[k] - self._ref_a[k]) / self._ref_T if self.drives[k].state == ds.OPERATION_ENABLED else 0.0

    def _ref_at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reference position and internal velocity feed-forward (len(t), 6) at plant times t."""
        frac = np.clip((t[:, None] - self._ref_t0) / self._ref_T, 0.0, 1.0)
        x = self._ref_a + frac * (self._ref_b - self._ref_a)
        v = np.where(frac < 1.0, (self._ref_b - self._ref_a) / self._ref_T, 0.0) * self.params.vff
        qs = [d.k for d in self.drives if d.state == ds.QUICK_STOP_ACTIVE]
        for k in qs:
            dec = max(self._param(self.drives[k], 0x6085) / abs(self.inc_per_m[k]), 1e-3)
            v0, x0 = self._qs_v[k], self._qs_x[k]
            tau = np.clip(t - self._qs_t[k], 0.0, abs(v0) / dec)
            x[:, k] = x0 + v0 * tau - 0.5 * math.copysign(dec, v0) * tau ** 2
            v[:, k] = 0.0
        return x, v

    def _integrate(self, dt: float) -> None:
        if dt <= 0 or self.plant_error is not None:
            return
        powered_any = any(d.state in (ds.OPERATION_ENABLED, ds.QUICK_STOP_ACTIVE) for d in self.drives)
        if not powered_any and self.plant.at_rest():
            self.plant.t += dt                    # all brakes closed and nothing moving: nothing to integrate
            return
        nsub = max(1, int(math.ceil(dt / self.params.substep - 1e-9)))
        t = self.plant.t + dt * np.arange(1, nsub + 1) / nsub
        x_ref, v_ff = self._ref_at(t)
        powered = np.array([d.state in (ds.OPERATION_ENABLED, ds.QUICK_STOP_ACTIVE) for d in self.drives])
        try:
            self.plant.step(dt, x_ref, v_ff, self._v_off, self._f_off, powered)
        except PlantError as e:
            self.plant_error = str(e)
            log.error("plant: %s - all drives fault", e)
            for d in self.drives:
                self._fault(d, 0x5000, f"mechanism: {e}")

    # ------------------------------------------------------------------ SYNC
    def _on_sync(self, can_id, data, timestamp):
        now = time.monotonic()
        with self.lock:
            self.sync_count += 1
            self.last_sync = now
            T = self._ref_T
            # (1) catch up when this SYNC is late (the drive held its last target meanwhile); at most one period
            # per SYNC - an overloaded mock drops simulated time (counted) instead of spiralling behind
            late = now - self.plant_wall
            if late > 0.5 * T:
                step = min(late, T)
                self._integrate(step)
                self.plant_wall += step
                if now - self.plant_wall > 0.5 * T:
                    self.overruns += 1
                    self.time_dropped += now - self.plant_wall
                    self.plant_wall = now
            # (2) TPDOs with the state after the previous period's integration
            for d in self.drives:
                if d.silent or d.nmt != NMT_OPERATIONAL:
                    continue
                for (m, st, keys, tt) in d.tpdo_codecs:
                    if 1 <= tt <= 240 and self.sync_count % tt == 0 or tt == 0:
                        vals = [self._live_value(d, i, s) for (i, s) in keys]
                        try:
                            self._send(d, m.cob_id, st.pack(*vals))
                        except struct.error:
                            pass
                d.glitch_inc = 0
            # (3) latch the RPDOs received before this SYNC
            for d in self.drives:
                if d.nmt != NMT_OPERATIONAL or d.silent:
                    continue
                if d.state == ds.OPERATION_ENABLED:
                    d.sync_armed = True
                for (cob, st, keys) in d.rpdo_codecs:
                    raw = d.rpdo_data.get(cob)
                    if raw is None or len(raw) < st.size:
                        continue
                    cw_new = None
                    for (i, s), v in zip(keys, st.unpack_from(raw)):
                        if i == 0x6040:
                            cw_new = v
                        elif i == 0x607A or i == 0x60C1:
                            d.target_inc = v
                        elif i == 0x60B1:
                            d.vel_off_inc = v
                        elif i == 0x60B2:
                            d.trq_off_pm = v
                    if cw_new is not None:
                        self._controlword(d, cw_new)
            # (4) new interpolation segment and one period of plant ahead
            self._new_segment()
            T = self._ref_T
            ahead = min(max(now + T - self.plant_wall, 0.5 * T), T)
            self._integrate(ahead)
            self.plant_wall += ahead
            self._check_following_error(T)
        if self.sync_hook is not None:
            self.sync_hook()

    def _new_segment(self) -> None:
        period = self._ip_period()
        self._ref_T = period
        xa = self._ref_at(np.array([self.plant.t]))[0][0]
        self._ref_t0 = self.plant.t
        for d in self.drives:
            k = d.k
            self._ref_a[k] = xa[k]
            if d.state == ds.OPERATION_ENABLED and (d.mode == ds.MODE_CSP or (d.mode == ds.MODE_IP and d.cw & ds.CW_BIT4)):
                tgt = d.target_inc
                lo, hi = self._param(d, 0x607D, 1), self._param(d, 0x607D, 2)
                d.limit_active = False
                if lo < hi and not lo <= tgt <= hi:
                    tgt = min(max(tgt, lo), hi)
                    d.limit_active = True
                self._ref_b[k] = self._m(k, tgt)
                if d.mode == ds.MODE_CSP:
                    self._v_off[k] = d.vel_off_inc / self.inc_per_m[k]
                    self._f_off[k] = d.trq_off_pm * self.n_per_pm[k]
                else:
                    self._v_off[k] = self._f_off[k] = 0.0
            elif d.state == ds.OPERATION_ENABLED:
                self._ref_b[k] = xa[k]
                self._v_off[k] = self._f_off[k] = 0.0
            else:
                self._ref_b[k] = xa[k]

    def _ip_period(self) -> float:
        d = self.drives[0]
        v, i = self._param(d, 0x60C2, 1), self._param(d, 0x60C2, 2)
        if i > 127:
            i -= 256
        p = v * 10.0 ** i
        return p if 1e-4 <= p <= 1.0 else self.cfg.cycle_period

    def _check_following_error(self, dt: float) -> None:
        x_now = None
        for d in self.drives:
            if d.state != ds.OPERATION_ENABLED or d.mode == ds.MODE_HOMING:
                d.fe_time = 0.0
                d.fe_active = False
                continue
            if x_now is None:
                x_now = self._ref_at(np.array([self.plant.t]))[0][0]
            k = d.k
            err = abs(x_now[k] - self.plant.xm[k]) * abs(self.inc_per_m[k])
            win = self._param(d, 0x6065)
            if win > 0 and err > win:
                d.fe_active = True
                d.fe_time += dt
                if d.fe_time >= self._param(d, 0x6066) / 1000.0:
                    self._fault(d, 0x8611, f"following error {err / abs(self.inc_per_m[k]) * 1e3:.2f} mm > window")
            else:
                d.fe_active = False
                d.fe_time = 0.0

    # ------------------------------------------------------------------ timer: heartbeats, watchdogs, free run
    def _next_heartbeat(self) -> float:
        due = [d.next_hb for d in self.drives
               if d.next_hb and not d.no_heartbeat and not d.silent and d.pcache.get((0x1017, 0), 0) > 0]
        return min(due) if due else time.monotonic() + TIMER_TICK

    def _heartbeats(self, now: float) -> None:
        """Heartbeat producers (0x1017) of the drives that are due."""
        for d in self.drives:
            hb_ms = d.pcache.get((0x1017, 0))
            if hb_ms is None:
                hb_ms = self._param(d, 0x1017)
            if hb_ms > 0 and now >= d.next_hb:
                if not d.no_heartbeat:
                    self._send(d, 0x700 + d.node.id, bytes([d.nmt]))
                d.next_hb = max(d.next_hb + hb_ms / 1000.0, now) if d.next_hb else now + hb_ms / 1000.0

    def _timer_tick(self, now: float) -> None:
        """Watchdogs (master heartbeat 0x1016, SYNC) and the free-running plant when no SYNC arrives."""
        with self.lock:
            for d in self.drives:
                if d.silent:
                    continue
                consumer = self._param(d, 0x1016, 1)
                c_id, c_ms = (consumer >> 16) & 0x7F, consumer & 0xFFFF
                if (c_ms > 0 and c_id == self.cfg.master_node_id and d.master_hb_time is not None
                        and now - d.master_hb_time > c_ms / 1000.0):
                    self._quick_stop_self(d, 0x8130, f"master heartbeat lost ({now - d.master_hb_time:.3f} s)")
                    d.master_hb_time = None        # report once; re-armed by the next master heartbeat
                if (d.state == ds.OPERATION_ENABLED and d.sync_armed and self.last_sync is not None
                        and now - self.last_sync > self.params.sync_timeout):
                    d.sync_armed = False
                    self._quick_stop_self(d, 0x8700, f"SYNC lost ({now - self.last_sync:.3f} s)")
            # free run: no SYNC -> keep the plant moving in wall-clock time; at most two periods per tick (an
            # overloaded mock drops simulated time instead, counted)
            lag = now - self.plant_wall
            if lag > 2.0 * self._ref_T and (self.last_sync is None or now - self.last_sync > 2.0 * self._ref_T):
                self._new_segment_hold()
                todo = min(lag, 2.0 * self._ref_T)
                self.time_dropped += lag - todo
                while todo > 1e-6:
                    step = min(todo, self._ref_T)
                    self._integrate(step)
                    todo -= step
                self.plant_wall = now

    def _new_segment_hold(self) -> None:
        xa = self._ref_at(np.array([self.plant.t]))[0][0]
        self._ref_t0 = self.plant.t
        self._ref_a[:] = xa
        self._ref_b[:] = xa

    # ------------------------------------------------------------------ fault injection
    def inject(self, kind: str, axis: int | None = None, value: float | None = None) -> str:
        """Inject a fault on ``axis`` (0-based): emcy [code], overcurrent, glitch [m], silent, stop_heartbeat, clear."""
        if kind not in FAULT_KINDS:
            raise ValueError(f"fault kind {kind!r}: expected one of {FAULT_KINDS}")
        if kind != "clear" and (axis is None or not 0 <= axis < self.n):
            raise ValueError(f"fault {kind}: expected an axis 0..{self.n - 1}, got {axis!r}")
        with self.lock:
            targets = self.drives if axis is None else [self.drives[axis]]
            d = targets[0]
            if kind == "emcy":
                code = int(value) if value is not None else 0x5000
                self._fault(d, code, f"injected EMCY 0x{code:04X}")
            elif kind == "overcurrent":
                self._fault(d, 0x2310, "injected over current")
            elif kind == "glitch":
                dx = 0.05 if value is None else float(value)
                d.glitch_inc = int(round(dx * self.inc_per_m[d.k]))
            elif kind == "silent":
                if not d.silent:
                    self.network.unsubscribe(d.node.sdo.rx_cobid, d.node.sdo.on_request)
                d.silent = True
            elif kind == "stop_heartbeat":
                d.no_heartbeat = True
            elif kind == "clear":
                for t in targets:
                    if t.silent:
                        self.network.subscribe(t.node.sdo.rx_cobid, t.node.sdo.on_request)
                    t.silent = False
                    t.no_heartbeat = False
                    t.glitch_inc = 0
        msg = f"injected {kind} on {'all' if axis is None else self.drives[axis].name}" + (
            f" ({value})" if value is not None else "")
        self.events.append(msg)
        log.warning("%s", msg)
        return msg

    # ------------------------------------------------------------------ observation
    def snapshot(self) -> dict:
        with self.lock:
            p = self.plant
            return {"t": p.t, "lam": p.lam.copy(), "lamd": p.lamd.copy(), "xm": p.xm.copy(), "force": p.force.copy(),
                    "tau": p.tau.copy(), "pose": p.pose.copy(), "twist": p.twist.copy(), "accel": p.accel.copy(),
                    "states": [d.state for d in self.drives], "nmt": [d.nmt for d in self.drives],
                    "sync_count": self.sync_count, "plant_error": self.plant_error,
                    "error_codes": [d.error_code for d in self.drives]}
