"""CANopen CiA 402 master for the six slider drives, on the ``canopen`` library (NMT, SDO, PDO, EMCY, heartbeat).

One object, one cycle, as in ros2_control: :meth:`DriveMaster.run` owns the SYNC period and calls the user's
``cycle_fn(feedback) -> command`` once per period::

    fb = read TPDOs (answers to the previous SYNC) -> supervise -> cmd = cycle_fn(fb) -> write RPDOs -> SYNC

The controlword of every drive is sequenced inside that cycle, so a fault seen on any axis puts the quick-stop
command into the RPDOs of all six before the same SYNC (synchronized halt). Outside ``run`` the same state machine
is driven over SDO. Heartbeat producer of the master and consumer of the drives run on an own timer thread
(python-can-remote's periodic tasks are broken, FIELD_NOTES).
"""
from __future__ import annotations

import collections
import gc
import logging
import os
import struct
import sys
import threading
import time
from dataclasses import dataclass
from typing import Callable, Optional

import can
import canopen
import numpy as np

from . import cia402 as ds
from .budget import BusBudget, BusBudgetError, bus_budget, check_budget  # noqa: F401  (BusBudgetError re-exported)
from .config import DriveConfig, eds_path, ip_period_encoding

log = logging.getLogger("hexaglide_drivers.master")

__all__ = ["DriveMaster", "CycleFeedback", "CycleCommand", "BusBudgetError", "DriveError", "CycleTiming"]

NMT_OPERATIONAL = 0x05
NMT_PRE_OPERATIONAL = 0x7F
NMT_NAMES = {0x00: "BOOT-UP", 0x04: "STOPPED", 0x05: "OPERATIONAL", 0x7F: "PRE-OPERATIONAL"}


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


class _Axis:
    """Per-drive bookkeeping shared between the notifier thread and the cycle."""

    def __init__(self, name: str, node_id: int, n_tpdo: int):
        self.name = name
        self.node_id = node_id
        self.hb_time: float | None = None        # monotonic time of the last heartbeat
        self.hb_state: int | None = None
        self.bootup = threading.Event()
        self.tpdo_data: list[bytes | None] = [None] * n_tpdo
        self.tpdo_count = [0] * n_tpdo
        self.tpdo_seen = [0] * n_tpdo
        self.missed_tpdo = 0
        self.emcy = collections.deque(maxlen=32)  # (monotonic time, code, register, text)
        self.emcy_pending: list[tuple] = []
        self.lost = False
        self.identity = ""


class DriveMaster:
    """Master of ``cfg.n`` CiA 402 drives on one CAN bus. See module docstring and docs/drivers.md."""

    def __init__(self, cfg: DriveConfig, bus: can.BusABC | None = None):
        self.cfg = cfg
        self.n = cfg.n
        self.names = list(cfg.names)
        self.scaling = cfg.scaling
        self.budget: BusBudget = bus_budget(cfg)
        self.timing = CycleTiming(cfg.cycle_period, cfg.deadline_tolerance)
        self.network = canopen.Network(bus)
        eds = str(eds_path())
        self.nodes = []
        for nid in cfg.node_ids:
            node = canopen.RemoteNode(nid, eds)
            node.sdo.RESPONSE_TIMEOUT = cfg.sdo_timeout
            node.sdo.MAX_RETRIES = 2
            self.network.add_node(node)
            self.nodes.append(node)
        self.axes = [_Axis(name, nid, len(cfg.tpdo)) for name, nid in zip(self.names, cfg.node_ids)]
        self._lock = threading.RLock()
        # --- PDO codecs (struct per map, in configured order)
        self._tpdo_structs = [struct.Struct("<" + "".join(e.fmt for e in m)) for m in cfg.tpdo]
        self._rpdo_structs = [struct.Struct("<" + "".join(e.fmt for e in m)) for m in cfg.rpdo]
        self._tpdo_names = [[e.name for e in m] for m in cfg.tpdo]
        self._rpdo_names = [[e.name for e in m] for m in cfg.rpdo]
        self._rpdo_cobs = [[0x200 + 0x100 * i + nid for nid in cfg.node_ids] for i in range(len(cfg.rpdo))]
        tn = cfg.tpdo_names()
        rn = cfg.rpdo_names()
        self.has_velocity_actual = "velocity_actual" in tn
        self.has_torque_actual = "torque_actual" in tn
        self.has_velocity_offset = "velocity_offset" in rn
        self.has_torque_offset = "torque_offset" in rn
        self._target_key = "target_position" if cfg.mode == "csp" else "ip_data"
        # --- state
        self.configured = False
        self.homed = False
        self._running = False
        self._cycle = 0
        self._target = "disabled"            # desired device state: enabled | switched_on | ready | disabled
        self._reset_fault = False
        self._halted = False
        self._halt_reason = ""
        self._halt_cycle = -1
        self._halt_request: str | None = None
        self._faults: dict[str, str] = {}     # key -> text (latched until recover)
        self._armed = False                   # supervise drive states (set once all were enabled)
        self._recovering = False              # a fault reset / re-enable is being sequenced in the cycle
        self._cycle_event = threading.Event()
        z = np.zeros(self.n)
        self._statusword = np.zeros(self.n, dtype=np.int64)
        self._state = [ds.UNKNOWN] * self.n
        self._pos_inc = np.zeros(self.n, dtype=np.int64)
        self._prev_pos_inc = np.zeros(self.n, dtype=np.int64)
        self._vel_inc = np.zeros(self.n)
        self._torque_pm = np.zeros(self.n, dtype=np.int64)
        self._fe_inc = np.zeros(self.n, dtype=np.int64)
        self.has_following_error = "following_error_actual" in cfg.tpdo_names()
        self._pos_valid = np.zeros(self.n, dtype=bool)
        self._cw = np.zeros(self.n, dtype=np.int64)
        self._sent_target_inc = np.zeros(self.n, dtype=np.int64)
        self._cmd_pos = z.copy()
        self._cmd_vel = z.copy()
        self._cmd_force = z.copy()
        self._have_cmd = False
        self.last_feedback: CycleFeedback | None = None
        self.halt_log: list[dict] = []        # every synchronized halt: cycle, reason, commanded controlwords
        self.realtime = False                         # the last run() got SCHED_FIFO
        self.lead_ns = 0                              # current compute lead before the SYNC deadline [ns]
        self._rx_rt_pending = False
        self.lost_detected_at: float | None = None     # monotonic time the last heartbeat loss was detected
        self.lost_last_heartbeat: float | None = None  # ... and the time of that drive's last heartbeat
        self._tgt = np.zeros(self.n, dtype=np.int64)
        self._vel_off = np.zeros(self.n, dtype=np.int64)
        self._trq_off = np.zeros(self.n, dtype=np.int64)
        # --- connect + background service (heartbeat producer / consumer)
        kwargs = cfg.bus.can_kwargs()
        if bus is None:
            self.network.connect(**kwargs)
        else:
            self.network.notifier = can.Notifier(bus, self.network.listeners, self.network.NOTIFIER_CYCLE)
        for ax, node in zip(self.axes, self.nodes):
            self.network.subscribe(0x700 + ax.node_id, self._make_hb_cb(ax))
            node.emcy.add_callback(self._make_emcy_cb(ax))
        self._service_stop = threading.Event()
        self._service = threading.Thread(target=self._service_loop, name="drive-master-service", daemon=True)
        self._service.start()
        log.info("drive master on %s, %d drives %s, cycle %.1f ms", cfg.bus.describe(), self.n, cfg.node_ids,
                 cfg.cycle_period * 1e3)

    # ------------------------------------------------------------------ callbacks (notifier thread)
    def _make_hb_cb(self, ax: _Axis):
        def cb(can_id, data, timestamp):
            st = data[0] & 0x7F if data else None
            ax.hb_time = time.monotonic()
            ax.hb_state = st
            if st == 0:
                ax.bootup.set()
        return cb

    def _make_emcy_cb(self, ax: _Axis):
        def cb(entry):
            item = (time.monotonic(), entry.code, entry.register, ds.describe_emcy(entry.code))
            ax.emcy.append(item)
            if entry.code != 0:
                ax.emcy_pending.append(item)
        return cb

    def _make_tpdo_cb(self, ax: _Axis, i: int):
        def cb(pdo_map):
            ax.tpdo_data[i] = bytes(pdo_map.data)
            ax.tpdo_count[i] += 1
            if self._rx_rt_pending:
                self._rx_rt_pending = False       # runs in the bus receive thread: give it SCHED_FIFO too
                try:
                    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(max(1, self.cfg.realtime_priority - 1)))
                except (OSError, AttributeError) as e:
                    log.debug("receive thread SCHED_FIFO: %s", e)
        return cb

    # ------------------------------------------------------------------ service thread
    def _service_loop(self) -> None:
        period = self.cfg.master_heartbeat_period
        tick = min(period, self.cfg.heartbeat_period / 4.0, 0.025)
        next_hb = time.monotonic()
        while not self._service_stop.is_set():
            now = time.monotonic()
            if now >= next_hb:
                try:
                    self.network.send_message(0x700 + self.cfg.master_node_id, bytes([NMT_OPERATIONAL]))
                except Exception as e:  # noqa: BLE001 - bus gone: keep supervising, report once
                    log.debug("master heartbeat send failed: %s", e)
                next_hb += period
                if next_hb < now:
                    next_hb = now + period
            self._check_heartbeats(now)
            self._service_stop.wait(tick)

    def _check_heartbeats(self, now: float) -> None:
        if not self.configured:
            return
        limit = self.cfg.heartbeat_timeout
        for ax in self.axes:
            t = ax.hb_time
            if t is not None and now - t > limit and not ax.lost:
                ax.lost = True
                self._add_fault(f"hb:{ax.name}", f"{ax.name} (node {ax.node_id}): heartbeat lost "
                                f"(silent {now - t:.3f} s > {limit:.3f} s = {self.cfg.heartbeat_loss_factor:g} periods)")
                self.lost_detected_at = now
                self.lost_last_heartbeat = t
            elif t is not None and now - t <= limit and ax.lost:
                ax.lost = False

    def _add_fault(self, key: str, text: str) -> None:
        with self._lock:
            if key not in self._faults:
                self._faults[key] = text
                log.error("fault: %s", text)

    # ------------------------------------------------------------------ SDO helpers
    def _sdo_write(self, k: int, index: int, sub: int | None, value: int) -> None:
        node = self.nodes[k]
        try:
            var = node.sdo[index] if sub is None else node.sdo[index][sub]
            var.raw = int(value)
        except Exception as e:  # noqa: BLE001 - canopen raises SdoAbortedError / SdoCommunicationError
            raise DriveError(f"{self.names[k]} (node {self.cfg.node_ids[k]}): SDO write 0x{index:04X}"
                             f"{'' if sub is None else f':{sub:02X}'} = {int(value)} failed: {e}") from e

    def _sdo_read(self, k: int, index: int, sub: int | None = None) -> int:
        node = self.nodes[k]
        try:
            var = node.sdo[index] if sub is None else node.sdo[index][sub]
            return int(var.raw)
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self.names[k]} (node {self.cfg.node_ids[k]}): SDO read 0x{index:04X}"
                             f"{'' if sub is None else f':{sub:02X}'} failed: {e}") from e

    # ------------------------------------------------------------------ configure
    def configure(self) -> BusBudget:
        """Budget check, NMT reset + boot-up wait, SDO configuration and PDO mapping, NMT start."""
        if self._running:
            raise RuntimeError("configure() while run() is active")
        budget = check_budget(self.cfg)
        log.info("%s", budget.table())
        cfg = self.cfg
        self.configured = False
        self.homed = False
        self._armed = False
        with self._lock:
            self._faults.clear()
        self._halted = False
        for ax in self.axes:
            ax.bootup.clear()
            ax.lost = False
            ax.hb_time = None
        for node in self.nodes:
            node.nmt.send_command(0x81)          # NMT reset node
        deadline = time.monotonic() + cfg.boot_timeout
        for ax in self.axes:
            ax.bootup.wait(max(0.0, deadline - time.monotonic()))
        missing = [f"{ax.name} (node {ax.node_id})" for ax in self.axes if not ax.bootup.is_set()]
        if missing:
            raise DriveError(f"no boot-up within {cfg.boot_timeout} s after NMT reset from: {', '.join(missing)} "
                             f"(bus {cfg.bus.describe()})")
        time.sleep(0.02)
        sc = self.scaling
        pmin_inc, pmax_inc = sc.limits_to_inc(cfg.position_min, cfg.position_max)
        fe_inc = sc.length_to_inc(cfg.following_error_window)
        vmax_inc = sc.abs_velocity_to_inc(cfg.max_velocity)
        qsd_inc = sc.abs_accel_to_inc(cfg.quick_stop_deceleration)
        ip_val, ip_idx = ip_period_encoding(cfg.cycle_period)
        mode = ds.MODE_CSP if cfg.mode == "csp" else ds.MODE_IP
        hb_ms = int(round(cfg.heartbeat_period * 1000))
        consumer = (cfg.master_node_id << 16) | int(round(cfg.master_heartbeat_timeout * 1000))
        for k in range(self.n):
            name = f"{self.names[k]} (node {self.cfg.node_ids[k]})"
            dev = self._sdo_read(k, 0x1000)
            if dev & 0xFFFF != 402:
                raise DriveError(f"{name}: device type 0x{dev:08X} is not a CiA 402 drive")
            modes = self._sdo_read(k, 0x6502)
            if not modes & (1 << (mode - 1)):
                raise DriveError(f"{name}: supported drive modes 0x{modes:08X} lack mode {mode} "
                                 f"({ds.MODE_NAMES[mode]}); set cycle.mode")
            rated_mnm = self._sdo_read(k, ds.RATED_TORQUE)
            want = sc.rated_torque[k] * 1000.0
            if abs(rated_mnm - want) > 0.01 * want:
                raise DriveError(f"{name}: rated torque 0x6076 = {rated_mnm} mN m but scaling.rated_torque = "
                                 f"{sc.rated_torque[k]} N m: force scaling would be wrong")
            enc = self._sdo_read(k, ds.ENCODER_RESOLUTION, 1)
            revs = self._sdo_read(k, ds.ENCODER_RESOLUTION, 2)
            if revs <= 0 or abs(enc / revs - sc.counts_per_rev[k]) > 0.5:
                raise DriveError(f"{name}: encoder resolution 0x608F = {enc}/{revs} increments/rev but "
                                 f"scaling.counts_per_rev = {sc.counts_per_rev[k]:g}")
            try:
                self.axes[k].identity = "vendor 0x%08X product 0x%08X rev 0x%08X serial %d" % tuple(
                    self._sdo_read(k, 0x1018, s) for s in (1, 2, 3, 4))
            except DriveError:
                self.axes[k].identity = "identity not readable"
            self._sdo_write(k, 0x1017, None, hb_ms)
            self._sdo_write(k, 0x1016, 1, consumer)
            self._sdo_write(k, 0x1005, None, 0x80)
            self._sdo_write(k, ds.MODES_OF_OPERATION, None, mode)
            self._sdo_write(k, ds.IP_PERIOD, 1, ip_val)
            self._sdo_write(k, ds.IP_PERIOD, 2, ip_idx)
            self._sdo_write(k, ds.SOFTWARE_LIMITS, 1, pmin_inc[k])
            self._sdo_write(k, ds.SOFTWARE_LIMITS, 2, pmax_inc[k])
            self._sdo_write(k, ds.FOLLOWING_ERROR_WINDOW, None, fe_inc[k])
            self._sdo_write(k, ds.QUICK_STOP_OPTION, None, cfg.quick_stop_option)
            self._sdo_write(k, ds.QUICK_STOP_DECELERATION, None, qsd_inc[k])
            self._sdo_write(k, ds.MAX_PROFILE_VELOCITY, None, vmax_inc[k])
            if cfg.homing.method == "drive":
                self._sdo_write(k, ds.HOMING_METHOD, None, cfg.homing.drive_method)
                self._sdo_write(k, ds.HOME_OFFSET, None, int(sc.offset[k]))
                self._sdo_write(k, ds.HOMING_SPEEDS, 1, sc.abs_velocity_to_inc(cfg.homing.search_speed)[k])
                self._sdo_write(k, ds.HOMING_SPEEDS, 2, sc.abs_velocity_to_inc(cfg.homing.zero_speed)[k])
                self._sdo_write(k, ds.HOMING_ACCELERATION, None, sc.abs_accel_to_inc(cfg.homing.acceleration)[k])
            self._write_pdo_mapping(k)
            self._sdo_write(k, ds.CONTROLWORD, None, ds.CW_DISABLE_VOLTAGE)
        for ax in self.axes:
            ax.hb_state = None
        for node in self.nodes:
            node.nmt.send_command(0x01)          # NMT start remote node
        # every drive must confirm OPERATIONAL in a heartbeat (0x1017 was just written)
        deadline = time.monotonic() + 3.0 * cfg.heartbeat_period + cfg.sdo_timeout
        while any(ax.hb_state != NMT_OPERATIONAL for ax in self.axes):
            if time.monotonic() > deadline:
                bad = [f"{ax.name}={NMT_NAMES.get(ax.hb_state, ax.hb_state)}" for ax in self.axes
                       if ax.hb_state != NMT_OPERATIONAL]
                raise DriveError(f"no OPERATIONAL heartbeat after NMT start from: {', '.join(bad)}")
            time.sleep(0.005)
        self._refresh_states_sdo()
        self._read_positions_sdo()
        self._target = "disabled"
        self.configured = True
        log.info("configured %d drives: %s", self.n, ", ".join(f"{a}={s}" for a, s in zip(self.names, self._state)))
        return budget

    def _write_pdo_mapping(self, k: int) -> None:
        node = self.nodes[k]
        ax = self.axes[k]
        try:
            for maps, cfg_maps, kind in ((node.rpdo, self.cfg.rpdo, "RPDO"), (node.tpdo, self.cfg.tpdo, "TPDO")):
                for i in range(1, 5):
                    pm = maps[i]
                    pm.clear()
                    pm.cob_id = pm.predefined_cob_id
                    pm.trans_type = 1                 # synchronous, every SYNC
                    if i <= len(cfg_maps):
                        for e in cfg_maps[i - 1]:
                            pm.add_variable(e.index, e.subindex, e.bits)
                        pm.enabled = True
                    else:
                        pm.enabled = False
                    pm.save()
                    if kind == "TPDO" and i <= len(cfg_maps):
                        pm.callbacks = [self._make_tpdo_cb(ax, i - 1)]
        except Exception as e:  # noqa: BLE001
            raise DriveError(f"{self.names[k]} (node {self.cfg.node_ids[k]}): writing the PDO mapping failed: {e}") from e

    def _refresh_states_sdo(self) -> None:
        for k in range(self.n):
            sw = self._sdo_read(k, ds.STATUSWORD)
            self._statusword[k] = sw
            self._state[k] = ds.decode_state(sw)

    def _read_positions_sdo(self) -> None:
        for k in range(self.n):
            self._pos_inc[k] = self._sdo_read(k, ds.POSITION_ACTUAL)
        self._prev_pos_inc[:] = self._pos_inc
        self._sent_target_inc[:] = self._pos_inc
        self._pos_valid[:] = True

    # ------------------------------------------------------------------ homing
    def home(self) -> None:
        """Homing per config: absolute (read + check, no motion) or the drives' homing mode (0x6098)."""
        if not self.configured:
            raise RuntimeError("home() before configure()")
        if self._running:
            raise RuntimeError("home() while run() is active: home before starting the cycle")
        cfg = self.cfg
        if cfg.homing.method == "absolute":
            self._read_positions_sdo()
            lam = self.scaling.inc_to_position(self._pos_inc)
            tol = cfg.homing.max_abs_error
            bad = [f"{self.names[k]} at {lam[k]:+.4f} m" for k in range(self.n)
                   if not cfg.position_min[k] - tol <= lam[k] <= cfg.position_max[k] + tol]
            if bad:
                raise DriveError("absolute homing: position outside the software limits (wrong scaling.offset?): "
                                 + ", ".join(bad))
            self.homed = True
            log.info("homed (absolute encoders): lambda = %s m", np.array2string(lam, precision=4))
            return
        # drive homing mode
        for k in range(self.n):
            self._sdo_write(k, ds.MODES_OF_OPERATION, None, ds.MODE_HOMING)
        self._sdo_state_machine("enabled", reset_fault=True)
        for k in range(self.n):
            self._sdo_write(k, ds.CONTROLWORD, None, ds.CW_ENABLE_OPERATION | ds.CW_BIT4)
        deadline = time.monotonic() + max(cfg.state_timeout, 30.0)
        done = np.zeros(self.n, dtype=bool)
        while not done.all():
            for k in np.flatnonzero(~done):
                sw = self._sdo_read(k, ds.STATUSWORD)
                if sw & ds.SW_OP_SPECIFIC_13:
                    raise DriveError(f"{self.names[k]}: homing error (statusword 0x{sw:04X})")
                if sw & ds.SW_OP_SPECIFIC_12 and sw & ds.SW_TARGET_REACHED:
                    done[k] = True
            if time.monotonic() > deadline:
                raise DriveError("homing did not finish: " + ", ".join(self.names[k] for k in np.flatnonzero(~done)))
            time.sleep(0.01)
        mode = ds.MODE_CSP if cfg.mode == "csp" else ds.MODE_IP
        for k in range(self.n):
            self._sdo_write(k, ds.CONTROLWORD, None, ds.CW_SWITCH_ON)
            self._sdo_write(k, ds.MODES_OF_OPERATION, None, mode)
        self._refresh_states_sdo()
        self._read_positions_sdo()
        self.homed = True
        log.info("homed (drive method %d)", cfg.homing.drive_method)

    # ------------------------------------------------------------------ state machine over SDO
    def _sdo_state_machine(self, target: str, reset_fault: bool) -> None:
        deadline = time.monotonic() + self.cfg.state_timeout
        want = {"enabled": ds.OPERATION_ENABLED, "switched_on": ds.SWITCHED_ON, "ready": ds.READY,
                "disabled": ds.SWITCH_ON_DISABLED, "halt": None}[target]
        prev = self._cw.copy()
        resets = np.zeros(self.n, dtype=int)
        while True:
            self._refresh_states_sdo()
            if target == "halt":
                ok = [s in (ds.QUICK_STOP_ACTIVE, ds.SWITCH_ON_DISABLED, ds.FAULT) for s in self._state]
            else:
                ok = [s == want for s in self._state]
            if all(ok):
                return
            if time.monotonic() > deadline:
                raise DriveError(f"state change to {target} timed out after {self.cfg.state_timeout} s: "
                                 + ", ".join(f"{a}={s}" for a, s in zip(self.names, self._state)))
            for k in range(self.n):
                if ok[k]:
                    continue
                if self._state[k] == ds.FAULT and not reset_fault:
                    raise DriveError(f"{self.names[k]} is in FAULT: recover() to reset it")
                cw = ds.next_controlword(self._state[k], target, int(prev[k]), reset_fault, self.cfg.quick_stop_option)
                if cw == ds.CW_FAULT_RESET:
                    resets[k] += 1
                    if resets[k] > 5:
                        raise DriveError(f"{self.names[k]}: fault reset did not clear the fault "
                                         f"(statusword 0x{int(self._statusword[k]):04X})")
                if cw == ds.CW_ENABLE_OPERATION:
                    pos = self._sdo_read(k, ds.POSITION_ACTUAL)
                    self._sdo_write(k, ds.TARGET_POSITION if self.cfg.mode == "csp" else ds.IP_DATA,
                                    None if self.cfg.mode == "csp" else 1, pos)
                self._sdo_write(k, ds.CONTROLWORD, None, cw)
                prev[k] = cw
            self._cw[:] = prev
            time.sleep(0.005)

    # ------------------------------------------------------------------ public state changes
    def enable(self, timeout: float | None = None) -> None:
        """All six to OPERATION ENABLED (fault reset by a bit-7 edge when needed). Requires homing."""
        if not self.configured:
            raise RuntimeError("enable() before configure()")
        if not self.homed:
            raise RuntimeError("enable() before home(): no motion command is accepted before homing")
        with self._lock:
            self._faults.clear()
        self._halted = False
        if self._running:
            self._request("enabled", reset_fault=True, timeout=timeout)
        else:
            self._sdo_state_machine("enabled", reset_fault=True)
            self._read_positions_sdo()
            self._target = "enabled"
        self._armed = True

    def disable(self, timeout: float | None = None) -> None:
        """All six to READY TO SWITCH ON (power stage off, brakes hold)."""
        self._armed = False
        if self._running:
            self._request("ready", reset_fault=False, timeout=timeout)
        else:
            self._sdo_state_machine("ready", reset_fault=False)
            self._target = "ready"

    def halt(self, reason: str = "halt requested") -> None:
        """Synchronized quick stop of all six (same cycle when running; SDO one after another otherwise)."""
        if self._running:
            self._halt_request = reason
            self._cycle_event.clear()
            deadline = time.monotonic() + 1.0
            while self._halt_request is not None and time.monotonic() < deadline:
                self._cycle_event.wait(0.05)
        else:
            self._latch_halt(reason)
            try:
                self._sdo_state_machine("halt", reset_fault=False)
            except DriveError as e:
                log.error("halt over SDO: %s", e)

    def recover(self, timeout: float | None = None) -> None:
        """Fault reset of the faulted drives, clear the halt latch and re-enable all six."""
        if not self.homed:
            raise RuntimeError("recover() before home()")
        with self._lock:
            self._faults.clear()
            for ax in self.axes:
                ax.emcy_pending.clear()
                ax.missed_tpdo = 0
                ax.lost = False
        self._halted = False
        self._halt_reason = ""
        if self._running:
            self._request("enabled", reset_fault=True, timeout=timeout)
        else:
            self._sdo_state_machine("enabled", reset_fault=True)
            self._read_positions_sdo()
            self._target = "enabled"
        self._armed = True

    def _request(self, target: str, reset_fault: bool, timeout: float | None) -> None:
        self._reset_fault = reset_fault
        self._recovering = True
        self._target = target
        want = {"enabled": ds.OPERATION_ENABLED, "ready": ds.READY, "switched_on": ds.SWITCHED_ON,
                "disabled": ds.SWITCH_ON_DISABLED}[target]
        deadline = time.monotonic() + (timeout if timeout is not None else self.cfg.state_timeout)
        first = self._cycle + 3           # states reported by TPDO lag the controlword by two SYNCs
        while True:
            if self._cycle >= first and all(s == want for s in self._state) and not self._halted:
                self._reset_fault = False
                self._recovering = False
                return
            if time.monotonic() > deadline or not self._running:
                self._reset_fault = False
                self._recovering = False
                if self._running:
                    self._add_fault("recover", f"state change to {target} timed out")
                raise DriveError(f"state change to {target} timed out: "
                                 + ", ".join(f"{a}={s}" for a, s in zip(self.names, self._state))
                                 + (f"; faults: {'; '.join(self.faults())}" if self.faults() else ""))
            time.sleep(0.005)

    def _latch_halt(self, reason: str) -> None:
        if not self._halted:
            self._halted = True
            self._halt_reason = reason
            self._halt_cycle = self._cycle
            log.warning("synchronized halt at cycle %d: %s", self._cycle, reason)

    def faults(self) -> list[str]:
        with self._lock:
            return list(self._faults.values())

    # ------------------------------------------------------------------ the cycle
    def run(self, cycle_fn: Callable[[CycleFeedback], Optional[CycleCommand]] | None,
            stop_event: threading.Event) -> dict:
        """Own the SYNC period until ``stop_event`` is set; returns the timing statistics."""
        if not self.configured:
            raise RuntimeError("run() before configure()")
        if self._running:
            raise RuntimeError("run() is already active")
        cfg = self.cfg
        period_ns = self.timing.period_ns
        spin_ns = int(cfg.spin_margin * 1e9)
        self.timing.reset()
        rt_set = False
        if cfg.realtime_priority > 0:
            try:     # Linux: applies to the calling thread only; the kernel's RT throttling stays in force
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(cfg.realtime_priority))
                rt_set = True
                log.info("cycle thread runs SCHED_FIFO priority %d", cfg.realtime_priority)
            except (OSError, AttributeError) as e:
                log.warning("SCHED_FIFO %d not available (%s): normal scheduling", cfg.realtime_priority, e)
        self.realtime = rt_set
        if rt_set:
            self._rx_rt_pending = True
        for ax in self.axes:
            ax.tpdo_seen = list(ax.tpdo_count)
            ax.missed_tpdo = 0
        self._prev_pos_inc[:] = self._pos_inc
        self._sent_target_inc[:] = self._pos_inc
        gc.collect()
        gc.freeze()
        old_switch = sys.getswitchinterval()
        if cfg.gil_switch_interval > 0:
            sys.setswitchinterval(cfg.gil_switch_interval)   # bounds how long another thread can keep the GIL
        self._running = True
        mono = time.monotonic_ns
        sleep = time.sleep
        deadline = mono() + period_ns
        first = True
        # The SYNC leaves at the absolute deadline; feedback, cycle_fn and the RPDOs are done `lead` before it.
        # lead adapts to the p99 of that work (+0.1 ms), within [0.1 ms, max_lead x period].
        lead = int(min(cfg.max_lead * period_ns, max(1e5, cfg.initial_lead * period_ns)))
        lead_max = int(cfg.max_lead * period_ns)
        work_ns = np.zeros(256, dtype=np.int64)
        try:
            while not stop_event.is_set():
                # ---- wait for deadline - lead: coarse sleep, then spin (yielding the GIL)
                target = deadline - lead
                while True:
                    now = mono()
                    rem = target - now
                    if rem <= 0:
                        break
                    if rem > spin_ns:
                        sleep((rem - spin_ns) * 1e-9)
                    else:
                        sleep(0)
                wake = now
                if now - deadline > period_ns:     # overran whole periods: drop them (counted as missed)
                    skip = (now - deadline) // period_ns
                    self.timing.skipped += int(skip)
                    self.timing.missed += int(skip)
                    deadline += skip * period_ns
                fb = self._read_feedback(deadline * 1e-9, first)
                first = False
                cmd = None
                if cycle_fn is not None:
                    try:
                        cmd = cycle_fn(fb)
                    except Exception as e:  # noqa: BLE001 - a crashing controller must stop the robot
                        log.exception("cycle_fn raised")
                        self._add_fault("cycle_fn", f"cycle function raised {type(e).__name__}: {e}")
                        cmd = None
                self._apply_command(cmd, fb)
                self._write_rpdos()
                done = mono()
                while True:                         # RPDOs are out: release the SYNC at the deadline
                    rem = deadline - mono()
                    if rem <= 0:
                        break
                    sleep((rem - spin_ns) * 1e-9 if rem > spin_ns else 0)
                self.network.sync.transmit()
                t_sync = mono()
                self.timing.record(t_sync, t_sync - deadline, done - wake)
                c = self._cycle
                work_ns[c & 255] = done - wake
                if c & 255 == 255:
                    lead = int(min(lead_max, max(100_000, np.percentile(work_ns, 99) + 100_000)))
                self.lead_ns = lead
                self._cycle += 1
                self._cycle_event.set()
                deadline += period_ns
        finally:
            self._running = False
            gc.unfreeze()
            sys.setswitchinterval(old_switch)
            if rt_set:
                try:
                    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
                except OSError:
                    pass
        return self.timing.stats()

    def _read_feedback(self, t: float, first: bool) -> CycleFeedback:
        n = self.n
        fresh = np.zeros(n, dtype=bool)
        sc = self.scaling
        period = self.cfg.cycle_period
        for k, ax in enumerate(self.axes):
            got = True
            for i, st in enumerate(self._tpdo_structs):
                c = ax.tpdo_count[i]
                if c == ax.tpdo_seen[i] or ax.tpdo_data[i] is None:
                    got = False
                    continue
                ax.tpdo_seen[i] = c
                vals = st.unpack_from(ax.tpdo_data[i])
                for name, v in zip(self._tpdo_names[i], vals):
                    if name == "position_actual":
                        self._prev_pos_inc[k] = self._pos_inc[k]
                        self._pos_inc[k] = v
                    elif name == "statusword":
                        self._statusword[k] = v
                        self._state[k] = ds.decode_state(v)
                    elif name == "torque_actual":
                        self._torque_pm[k] = v
                    elif name == "velocity_actual":
                        self._vel_inc[k] = v
                    elif name == "following_error_actual":
                        self._fe_inc[k] = v
            fresh[k] = got
            if got:
                ax.missed_tpdo = 0
                if not self.has_velocity_actual:
                    self._vel_inc[k] = (self._pos_inc[k] - self._prev_pos_inc[k]) / period
            elif not first:
                ax.missed_tpdo += 1
        self._supervise(fresh, first)
        position = sc.inc_to_position(self._pos_inc)
        velocity = sc.inc_to_velocity(self._vel_inc)
        force = sc.permille_to_force(self._torque_pm)
        all_enabled = all(s == ds.OPERATION_ENABLED for s in self._state)
        fb = CycleFeedback(t=t, cycle=self._cycle, position=position, velocity=velocity, force=force,
                           statusword=self._statusword.copy(), state=list(self._state), fresh=fresh,
                           faults=self.faults(), all_enabled=all_enabled, homed=self.homed, halted=self._halted,
                           following_error=(self._fe_inc / np.abs(sc.inc_per_m)) if self.has_following_error else None)
        self.last_feedback = fb
        return fb

    def _supervise(self, fresh: np.ndarray, first: bool) -> None:
        cfg = self.cfg
        for k, ax in enumerate(self.axes):
            if ax.emcy_pending:
                pend, ax.emcy_pending = ax.emcy_pending, []
                for (_, code, reg, text) in pend:
                    self._add_fault(f"emcy:{ax.name}:{code:04X}", f"{ax.name}: EMCY 0x{code:04X} {text} "
                                    f"(error register 0x{reg:02X})")
            st = self._state[k]
            if self._recovering:
                pass                  # the reset / enable sequence is in progress: states lag by two cycles
            elif st == ds.FAULT or st == ds.FAULT_REACTION:
                self._add_fault(f"state:{ax.name}", f"{ax.name}: drive in {st} (statusword 0x{int(self._statusword[k]):04X})")
            elif self._armed and st == ds.QUICK_STOP_ACTIVE and not self._halted:
                self._add_fault(f"state:{ax.name}", f"{ax.name}: drive quick-stopped on its own")
            if self._armed and ax.hb_state is not None and ax.hb_state != NMT_OPERATIONAL:
                self._add_fault(f"nmt:{ax.name}", f"{ax.name}: NMT state {NMT_NAMES.get(ax.hb_state, ax.hb_state)}")
            if ax.missed_tpdo >= cfg.max_missed_tpdo:
                self._add_fault(f"tpdo:{ax.name}", f"{ax.name}: no TPDO for {ax.missed_tpdo} cycles")
            if fresh[k] and self._armed and not first:
                step = abs(self._pos_inc[k] - self._prev_pos_inc[k]) / abs(self.scaling.inc_per_m[k])
                lim = cfg.max_command_step_factor * cfg.max_velocity[k] * cfg.cycle_period + cfg.following_error_window[k]
                if step > lim:
                    self._add_fault(f"jump:{ax.name}", f"{ax.name}: implausible position step {step * 1e3:.2f} mm "
                                    f"in one cycle (> {lim * 1e3:.2f} mm)")
                    self._pos_inc[k] = self._prev_pos_inc[k]     # reject the sample, keep the last plausible one
                    if not self.has_velocity_actual:
                        self._vel_inc[k] = 0.0
        if self._halt_request is not None:
            self._latch_halt(self._halt_request)
            self._halt_request = None
        if self._faults and not self._halted and (self._armed or self._target == "enabled"):
            self._latch_halt("; ".join(self.faults()))

    def _apply_command(self, cmd: CycleCommand | None, fb: CycleFeedback) -> None:
        cfg = self.cfg
        if cmd is not None:
            try:
                pos = np.asarray(cmd.position, dtype=float).reshape(self.n)
                vel = (np.zeros(self.n) if cmd.velocity is None
                       else np.asarray(cmd.velocity, dtype=float).reshape(self.n))
                frc = np.zeros(self.n) if cmd.force is None else np.asarray(cmd.force, dtype=float).reshape(self.n)
                if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)) and np.all(np.isfinite(frc))):
                    raise ValueError("non-finite value")
                self._cmd_pos = pos
                self._cmd_vel = vel
                self._cmd_force = frc
                self._have_cmd = True
            except (ValueError, TypeError) as e:
                self._add_fault("command", f"invalid cycle command ({e}): {cmd!r}"[:300])
                if not self._halted:
                    self._latch_halt(f"invalid cycle command ({e})")
        motion = (self.homed and fb.all_enabled and not self._halted and self._target == "enabled"
                  and self._have_cmd)
        sc = self.scaling
        if motion:
            pos = np.clip(self._cmd_pos, cfg.position_min, cfg.position_max)
            tgt = sc.position_to_inc(pos)
            step = np.abs(tgt - self._sent_target_inc) / np.abs(sc.inc_per_m)
            lim = cfg.max_command_step_factor * cfg.max_velocity * cfg.cycle_period
            if np.any(step > lim):
                k = int(np.argmax(step - lim))
                self._add_fault("command_step", f"{self.names[k]}: command step {step[k] * 1e3:.2f} mm > "
                                f"{lim[k] * 1e3:.2f} mm per cycle (start from the feedback position)")
                self._latch_halt(self.faults()[-1])
                motion = False
        if motion:
            self._tgt = tgt
            self._vel_off = sc.velocity_to_inc(np.clip(self._cmd_vel, -cfg.max_velocity, cfg.max_velocity))
            self._trq_off = sc.force_to_permille(np.clip(self._cmd_force, -cfg.max_force, cfg.max_force))
        else:
            # hold, no feed-forward: an enabled drive keeps its last target (never chase a possibly glitched
            # measurement); a drive that is not enabled tracks its actual position so enabling starts there
            oe = np.array([s == ds.OPERATION_ENABLED for s in self._state])
            self._tgt = np.where(oe, self._sent_target_inc, self._pos_inc)
            self._vel_off = np.zeros(self.n, dtype=np.int64)
            self._trq_off = np.zeros(self.n, dtype=np.int64)
        # controlwords
        target = "halt" if self._halted else self._target
        qso = cfg.quick_stop_option
        for k in range(self.n):
            cw = ds.next_controlword(self._state[k], target, int(self._cw[k]), self._reset_fault, qso)
            if cw == ds.CW_ENABLE_OPERATION and cfg.mode == "ip" and self._state[k] == ds.OPERATION_ENABLED:
                cw |= ds.CW_BIT4
            self._cw[k] = cw
        if self._halted and (not self.halt_log or self.halt_log[-1]["cycle"] != self._halt_cycle):
            self.halt_log.append({"cycle": self._halt_cycle, "reason": self._halt_reason,
                                  "controlwords": [int(c) for c in self._cw], "sent_cycle": self._cycle})

    def _write_rpdos(self) -> None:
        send = self.network.send_message
        values = {"controlword": self._cw, self._target_key: self._tgt,
                  "velocity_offset": self._vel_off, "torque_offset": self._trq_off}
        for i, st in enumerate(self._rpdo_structs):
            names = self._rpdo_names[i]
            cobs = self._rpdo_cobs[i]
            cols = [values[nm] for nm in names]
            for k in range(self.n):
                send(cobs[k], st.pack(*[int(c[k]) for c in cols]))
        self._sent_target_inc[:] = self._tgt

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self) -> list[dict]:
        """diagnostic_msgs/DiagnosticStatus-like dicts: one per drive plus one for the bus/cycle."""
        out = []
        now = time.monotonic()
        faults = self.faults()
        for k, ax in enumerate(self.axes):
            mine = [f for f in faults if f.startswith(ax.name + ":") or f.startswith(ax.name + " ")]
            st = self._state[k]
            level = 2 if (mine or st in (ds.FAULT, ds.FAULT_REACTION) or ax.lost) else (
                0 if st == ds.OPERATION_ENABLED or not self._armed else 1)
            hb_age = (now - ax.hb_time) if ax.hb_time is not None else float("nan")
            values = {
                "node_id": str(ax.node_id), "state": st, "statusword": f"0x{int(self._statusword[k]):04X}",
                "nmt": NMT_NAMES.get(ax.hb_state, str(ax.hb_state)), "heartbeat_age_s": f"{hb_age:.3f}",
                "heartbeat_lost": str(ax.lost), "position_m": f"{float(self.scaling.inc_to_position(self._pos_inc)[k]):.6f}",
                "missed_tpdo": str(ax.missed_tpdo), "identity": ax.identity,
                "emcy_history": "; ".join(f"0x{c:04X} {t}" for (_, c, _, t) in list(ax.emcy)[-8:]) or "none",
            }
            out.append({"name": f"hexaglide_drivers: {ax.name}", "hardware_id": f"canopen node {ax.node_id}",
                        "level": level, "message": "; ".join(mine) if mine else st, "values": values})
        ts = self.timing.stats()
        bvals = {"bus": self.cfg.bus.describe(), "bus_load_percent": f"{100 * self.budget.load:.1f}",
                 "bus_load_max_percent": f"{100 * self.budget.max_load:.0f}",
                 "cycle_period_ms": f"{self.cfg.cycle_period * 1e3:g}", "cycles": str(ts["cycles"]),
                 "missed_deadlines": str(ts["missed"]), "homed": str(self.homed), "halted": str(self._halted),
                 "halt_reason": self._halt_reason or "none"}
        for key in ("jitter_ms", "compute_ms"):
            if key in ts:
                bvals[f"{key}_p99"] = f"{ts[key]['p99']:.3f}"
                bvals[f"{key}_max"] = f"{ts[key]['max']:.3f}"
        out.append({"name": "hexaglide_drivers: bus", "hardware_id": self.cfg.bus.describe(),
                    "level": 2 if self._halted else 0,
                    "message": ("halted: " + self._halt_reason) if self._halted else "ok", "values": bvals})
        return out

    # ------------------------------------------------------------------ teardown
    def shutdown(self) -> None:
        """Disable the drives (best effort), stop the master heartbeat and close the bus."""
        if self._running:
            raise RuntimeError("shutdown() while run() is active: set its stop_event first")
        if self.configured:
            for k in range(self.n):
                if self.axes[k].lost:
                    continue                          # a drive that is gone would only cost SDO timeouts
                self.nodes[k].sdo.MAX_RETRIES = 0
                try:
                    self._sdo_write(k, ds.CONTROLWORD, None, ds.CW_SHUTDOWN)
                except DriveError as e:
                    log.warning("shutdown: %s", e)
        self.configured = False
        self._service_stop.set()
        self._service.join(2.0)
        try:
            self.network.disconnect()
        except Exception as e:  # noqa: BLE001
            log.debug("disconnect: %s", e)

    def __enter__(self) -> "DriveMaster":
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()

