"""CANopen CiA 402 master for the six slider drives, on the ``canopen`` library (NMT, SDO, PDO, EMCY, heartbeat).

One object, one cycle, as in ros2_control: :meth:`DriveMaster.run` owns the SYNC period and calls the user's
``cycle_fn(feedback) -> command`` once per period::

    read every received frame -> supervise -> cmd = cycle_fn(fb) -> write RPDOs -> SYNC at the deadline

While ``run`` is active the cycle thread is the only thread that touches the bus: canopen's notifier is paused,
the cycle reads the TPDOs itself and hands heartbeats, EMCY and SDO answers to canopen (``Network.notify``), and
the master heartbeat goes out from the cycle. No other thread of the process competes with it for the GIL.
The controlword of every drive is sequenced inside that cycle, so a fault seen on any axis puts the quick-stop
command into the RPDOs of all six before the same SYNC (synchronized halt). Outside ``run`` the drives are
configured and sequenced over SDO (:mod:`hexaglide_drivers.sdo_setup`), with a service thread for the master
heartbeat, the heartbeat consumer and node guarding (drives without a heartbeat producer).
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

from . import cia301 as co
from . import cia402 as ds
from .budget import BusBudget, BusBudgetError, bus_budget, check_budget  # noqa: F401  (BusBudgetError re-exported)
from .config import DriveConfig
from .cycle import CycleCommand, CycleFeedback, CycleTiming, DriveError
from .sdo_setup import NMT_RESET_NODE, NMT_START, DriveFacts, DriveSetup, SdoAccess
from .transport import drain, open_bus

log = logging.getLogger("hexaglide_drivers.master")

__all__ = ["DriveMaster", "CycleFeedback", "CycleCommand", "BusBudgetError", "DriveError", "CycleTiming"]

NMT_OPERATIONAL = co.NMT_OPERATIONAL
NMT_PRE_OPERATIONAL = co.NMT_PRE_OPERATIONAL
NMT_NAMES = co.NMT_STATE_NAMES
BOOT_PROBE_TIMEOUT = 0.3       # [s] SDO probe of a drive whose boot-up message was not seen
NOTIFIER_CYCLE = 0.05          # [s] canopen notifier poll: bounds how long pausing it for run() takes
SHUTDOWN_SDO_TIMEOUT = 0.3     # [s] per SDO transfer during shutdown (a silent drive costs at most ~2x this)
STATE_WANT = {"enabled": ds.OPERATION_ENABLED, "ready": ds.READY, "switched_on": ds.SWITCHED_ON,
              "disabled": ds.SWITCH_ON_DISABLED}

#: called after each SYNC with (sync time, lateness, wake -> RPDO time, deadlines skipped) [ns]
PostSync = Callable[[int, int, int, int], None]


class _Axis:
    """Per-drive bookkeeping: heartbeat / node guarding, TPDO buffers, EMCY history, loss flag."""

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
        self.emcy: collections.deque = collections.deque(maxlen=32)  # (monotonic time, code, register, text)
        self.emcy_pending: list[tuple] = []
        self.lost = False
        self.identity = ""
        self.facts: DriveFacts | None = None
        self.guarding = False                     # node guarding instead of its heartbeat
        self.next_guard = 0.0                     # monotonic time of the next guarding RTR
        self.toggle: int | None = None            # toggle bit of the last guarding answer


@dataclass
class _StateRequest:
    """A CiA 402 state change sequenced by the running cycle (see :meth:`DriveMaster.begin_request`)."""

    target: str
    first_cycle: int            # states reported by TPDO lag the controlword by two SYNCs
    deadline: float             # monotonic


class DriveMaster:
    """Master of ``cfg.n`` CiA 402 drives on one CAN bus. See module docstring and docs/drivers.md."""

    def __init__(self, cfg: DriveConfig, bus: can.BusABC | None = None):
        self.cfg = cfg
        self.n = cfg.n
        self.names = list(cfg.names)
        self.scaling = cfg.scaling
        self.budget: BusBudget = bus_budget(cfg)
        self.timing = CycleTiming(cfg.cycle_period, cfg.deadline_tolerance)
        self._own_bus = bus is None
        self.bus = open_bus(cfg.bus) if bus is None else bus
        self.network = canopen.Network(self.bus)
        self.nodes: list[canopen.RemoteNode] = []
        for nid, eds in zip(cfg.node_ids, cfg.eds):          # each drive with its own EDS / DCF
            node = canopen.RemoteNode(nid, eds)
            node.sdo.RESPONSE_TIMEOUT = cfg.sdo_timeout
            node.sdo.MAX_RETRIES = 2
            self.network.add_node(node)
            self.nodes.append(node)
        self.sdo = SdoAccess(self.nodes, self.names, cfg.node_ids)
        self.setup = DriveSetup(cfg, self.nodes, self.sdo)
        self.axes = [_Axis(name, nid, len(cfg.tpdo)) for name, nid in zip(self.names, cfg.node_ids)]
        self._lock = threading.RLock()
        # --- PDO codecs (struct per map, in configured order) and the TPDO routes of the cycle's own receive
        self._tpdo_structs = [struct.Struct("<" + "".join(e.fmt for e in m)) for m in cfg.tpdo]
        self._rpdo_structs = [struct.Struct("<" + "".join(e.fmt for e in m)) for m in cfg.rpdo]
        self._tpdo_names = [[e.name for e in m] for m in cfg.tpdo]
        self._rpdo_names = [[e.name for e in m] for m in cfg.rpdo]
        self._rpdo_cobs = [[0x200 + 0x100 * i + nid for nid in cfg.node_ids] for i in range(len(cfg.rpdo))]
        self._tpdo_route = {0x180 + 0x100 * i + ax.node_id: (ax, i)
                            for ax in self.axes for i in range(len(cfg.tpdo))}
        tn, rn = cfg.tpdo_names(), cfg.rpdo_names()
        self.has_velocity_actual = "velocity_actual" in tn
        self.has_torque_actual = "torque_actual" in tn
        self.has_following_error = "following_error_actual" in tn
        self.has_velocity_offset = "velocity_offset" in rn
        self.has_torque_offset = "torque_offset" in rn
        self._target_key = "target_position" if cfg.mode == "csp" else "ip_data"
        self._qso = np.full(self.n, cfg.quick_stop_option)   # the quick stop option each drive holds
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
        self._request: _StateRequest | None = None
        self._cycle_event = threading.Event()
        z = np.zeros(self.n)
        self._statusword = np.zeros(self.n, dtype=np.int64)
        self._state = [ds.UNKNOWN] * self.n
        self._pos_inc = np.zeros(self.n, dtype=np.int64)
        self._prev_pos_inc = np.zeros(self.n, dtype=np.int64)
        self._vel_inc = np.zeros(self.n)
        self._torque_pm = np.zeros(self.n, dtype=np.int64)
        self._fe_inc = np.zeros(self.n, dtype=np.int64)
        self._cw = np.zeros(self.n, dtype=np.int64)
        self._sent_target_inc = np.zeros(self.n, dtype=np.int64)
        self._cmd_pos = z.copy()
        self._cmd_vel = z.copy()
        self._cmd_force = z.copy()
        self._have_cmd = False
        self._tgt = np.zeros(self.n, dtype=np.int64)
        self._vel_off = np.zeros(self.n, dtype=np.int64)
        self._trq_off = np.zeros(self.n, dtype=np.int64)
        self._next_hb = 0.0
        self.last_feedback: CycleFeedback | None = None
        self.halt_log: list[dict] = []        # every synchronized halt: cycle, reason, commanded controlwords
        self.realtime = False                 # the last run() got SCHED_FIFO
        self.lead_ns = 0                      # current compute lead before the SYNC deadline [ns]
        self.lost_detected_at: float | None = None     # monotonic time the last heartbeat loss was detected
        self.lost_last_heartbeat: float | None = None  # ... and the time of that drive's last heartbeat
        self.bus_error = ""                   # the last send/receive error of the transport ('' = healthy)
        self._silent_cycles = 0               # consecutive cycles without any received frame
        # --- receive + background service (heartbeat producer / consumer while the cycle is not running)
        self._start_notifier()
        for ax, node in zip(self.axes, self.nodes):
            self.network.subscribe(0x700 + ax.node_id, self._make_hb_cb(ax))
            node.emcy.add_callback(self._make_emcy_cb(ax))
        self._service_stop = threading.Event()
        self._service = threading.Thread(target=self._service_loop, name="drive-master-service", daemon=True)
        self._service.start()
        log.info("drive master on %s, %d drives %s, cycle %.1f ms", cfg.bus.describe(), self.n, cfg.node_ids,
                 cfg.cycle_period * 1e3)

    # ------------------------------------------------------------------ receive paths
    def _start_notifier(self) -> None:
        self.network.notifier = can.Notifier(self.bus, self.network.listeners, NOTIFIER_CYCLE)

    def _stop_notifier(self) -> None:
        notifier, self.network.notifier = self.network.notifier, None
        if notifier is not None:
            notifier.stop(timeout=2.0)

    def _make_hb_cb(self, ax: _Axis):
        def cb(can_id, data, timestamp):
            st = data[0] & 0x7F if data else None
            if ax.guarding and data and st != co.NMT_BOOTUP:
                toggle = data[0] & co.GUARD_TOGGLE
                if toggle == ax.toggle:
                    return                         # CiA 301: an answer that does not toggle is not an answer
                ax.toggle = toggle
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

    def _receive(self) -> None:
        """Every frame received since the last cycle: TPDOs into the axis buffers, the rest to canopen."""
        route = self._tpdo_route
        notify = self.network.notify
        got = 0
        try:
            for msg in drain(self.bus):
                got += 1
                if msg.is_error_frame or msg.is_remote_frame:
                    continue
                r = route.get(msg.arbitration_id)
                if r is not None:
                    ax, i = r
                    ax.tpdo_data[i] = bytes(msg.data)
                    ax.tpdo_count[i] += 1
                else:
                    notify(msg.arbitration_id, msg.data, msg.timestamp)
        except (can.CanError, OSError) as e:
            self._bus_failed(f"receive: {e}")
        # nothing at all for max_missed_tpdo cycles - not even the echo of our own frames: the transport is gone
        self._silent_cycles = 0 if got else self._silent_cycles + 1
        if self._silent_cycles == self.cfg.max_missed_tpdo:
            self._bus_failed(f"no frame received for {self._silent_cycles} cycles (the transport, or every drive, "
                             f"is gone)")

    def _bus_failed(self, why: str) -> None:
        if not self.bus_error:
            self.bus_error = why
        self._add_fault("bus", f"CAN transport failed ({why})")

    # ------------------------------------------------------------------ heartbeats
    def _service_loop(self) -> None:
        tick = min(self.cfg.master_heartbeat_period, self.cfg.heartbeat_period / 4.0, 0.025)
        while not self._service_stop.wait(tick):
            if not self._running:                 # while running, the cycle does this itself
                self._heartbeat_tick(time.monotonic())

    def _heartbeat_tick(self, now: float) -> None:
        """Master heartbeat when due, node guarding requests when due, then the heartbeat / guarding watch."""
        if now >= self._next_hb:
            try:
                self.network.send_message(0x700 + self.cfg.master_node_id, bytes([NMT_OPERATIONAL]))
            except Exception as e:  # noqa: BLE001 - bus gone: keep supervising, report once
                self._bus_failed(f"heartbeat send: {e}") if self.configured else log.debug("heartbeat: %s", e)
            self._next_hb = max(self._next_hb + self.cfg.master_heartbeat_period, now)
        for ax in self.axes:
            if ax.guarding and now >= ax.next_guard:
                try:
                    self.bus.send(can.Message(arbitration_id=co.ERROR_CONTROL_BASE + ax.node_id, is_remote_frame=True,
                                              dlc=1, is_extended_id=False))
                except (can.CanError, OSError) as e:
                    self._bus_failed(f"guarding request: {e}") if self.configured else log.debug("guard: %s", e)
                ax.next_guard = max(ax.next_guard + self.cfg.heartbeat_period, now)
        if not self.configured:
            return
        limit = self.cfg.heartbeat_timeout
        for ax in self.axes:
            t = ax.hb_time
            if t is not None and now - t > limit and not ax.lost:
                ax.lost = True
                what = "node guarding answers lost" if ax.guarding else "heartbeat lost"
                self._add_fault(f"hb:{ax.name}", f"{ax.name} (node {ax.node_id}): {what} "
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

    # ------------------------------------------------------------------ configure / home (SDO, not running)
    def reconnect(self) -> None:
        """Close and reopen the CAN transport (after it failed); the drives must be configured again.

        The new bus is opened first: if that fails (the interface is still gone) the error propagates and the old
        one stays in place, so the call can simply be repeated."""
        if self._running:
            raise RuntimeError("reconnect() while run() is active")
        if self._own_bus:
            bus = open_bus(self.cfg.bus)
            self._stop_notifier()
            try:
                self.bus.shutdown()
            except Exception as e:  # noqa: BLE001 - the transport is gone anyway
                log.debug("bus shutdown: %s", e)
            self.bus = bus
            self.network.bus = bus
        else:
            self._stop_notifier()
        self._start_notifier()
        self.configured = self.homed = False
        self.bus_error = ""
        log.info("CAN transport reopened: %s", self.cfg.bus.describe())

    def configure(self) -> BusBudget:
        """Budget check, NMT reset + boot-up wait, probe (identity, capacity, units), SDO configuration and PDO
        mapping, NMT start confirmed by every drive's heartbeat or node guarding answer."""
        if self._running:
            raise RuntimeError("configure() while run() is active")
        budget = check_budget(self.cfg)
        log.info("%s", budget.table())
        cfg = self.cfg
        self.configured = self.homed = self._armed = self._halted = False
        self.bus_error = ""
        with self._lock:
            self._faults.clear()
        for ax in self.axes:
            ax.bootup.clear()
            ax.lost = False
            ax.hb_time = None
            ax.guarding = False
            ax.toggle = None
        for node in self.nodes:
            node.nmt.send_command(NMT_RESET_NODE)
        self._wait_boot()
        for k in range(self.n):
            facts = self.setup.probe(k)
            self.axes[k].facts = facts
            self.axes[k].identity = facts.describe_identity()
        self.scaling = self.setup.scaling()
        for k, ax in enumerate(self.axes):
            self.setup.configure(k, self.scaling)
            ax.guarding = ax.facts.error_control == "guarding"
            ax.next_guard = 0.0
        self._qso = self.setup.quick_stop_options()
        for ax in self.axes:
            ax.hb_state = None
        for node in self.nodes:
            node.nmt.send_command(NMT_START)
        # every drive must confirm OPERATIONAL in a heartbeat / guarding answer (0x1017 / 0x100C were just written)
        deadline = time.monotonic() + 3.0 * cfg.heartbeat_period + cfg.sdo_timeout
        while any(ax.hb_state != NMT_OPERATIONAL for ax in self.axes):
            if time.monotonic() > deadline:
                bad = [f"{ax.name}={NMT_NAMES.get(ax.hb_state, ax.hb_state)}" for ax in self.axes
                       if ax.hb_state != NMT_OPERATIONAL]
                raise DriveError(f"no OPERATIONAL heartbeat / guarding answer after NMT start from: {', '.join(bad)}")
            time.sleep(0.005)
        self._refresh_states_sdo()
        self._read_positions_sdo()
        self._target = "disabled"
        self.configured = True
        log.info("configured %d drives: %s", self.n, ", ".join(f"{a}={s}" for a, s in zip(self.names, self._state)))
        return budget

    def _wait_boot(self) -> None:
        """Boot-up messages after the NMT reset; a drive whose boot-up was missed but that answers SDO is taken
        (with a note), the others are reported missing by name."""
        cfg = self.cfg
        deadline = time.monotonic() + cfg.boot_timeout
        for ax in self.axes:
            ax.bootup.wait(max(0.0, deadline - time.monotonic()))
        missing = []
        for k, ax in enumerate(self.axes):
            if ax.bootup.is_set():
                continue
            sdo = self.nodes[k].sdo
            old = sdo.RESPONSE_TIMEOUT
            sdo.RESPONSE_TIMEOUT = min(old, BOOT_PROBE_TIMEOUT)
            try:
                self.sdo.read(k, co.DEVICE_TYPE)
                log.warning("%s (node %d): no boot-up message within %g s, but it answers SDO", ax.name,
                            ax.node_id, cfg.boot_timeout)
            except DriveError:
                missing.append(f"{ax.name} (node {ax.node_id})")
            finally:
                sdo.RESPONSE_TIMEOUT = old
        if missing:
            raise DriveError(f"no boot-up within {cfg.boot_timeout} s after NMT reset (and no SDO answer) from: "
                             f"{', '.join(missing)} (bus {cfg.bus.describe()})")
        time.sleep(0.02)

    def _refresh_states_sdo(self) -> None:
        sw, states = self.setup.read_states()
        self._statusword[:] = sw
        self._state = states

    def _read_positions_sdo(self) -> None:
        self._pos_inc[:] = self.setup.read_positions()
        self._prev_pos_inc[:] = self._pos_inc
        self._sent_target_inc[:] = self._pos_inc

    def _sdo_state_machine(self, target: str, reset_fault: bool) -> None:
        sw, states = self.setup.state_machine(target, reset_fault, self._cw)
        self._statusword[:] = sw
        self._state = states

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
        self.setup.home_with_drives(self._cw)
        self._refresh_states_sdo()
        self._read_positions_sdo()
        self.homed = True
        log.info("homed (drive method %d)", cfg.homing.drive_method)

    # ------------------------------------------------------------------ state changes
    def begin_request(self, target: str, reset_fault: bool, timeout: float | None = None) -> None:
        """Start a state change of all drives that the running cycle sequences; never blocks.

        ``target`` is enabled | ready | switched_on | disabled. Poll :meth:`poll_request` for the outcome.
        """
        if target not in STATE_WANT:
            raise ValueError(f"state request {target!r}: expected one of {sorted(STATE_WANT)}")
        if target == "enabled":
            if not self.homed:
                raise DriveError("enable before homing: no motion command is accepted before homing")
            with self._lock:
                self._faults.clear()
                for ax in self.axes:
                    ax.emcy_pending.clear()
                    ax.missed_tpdo = 0
                    ax.lost = False
            self._halted = False
            self._halt_reason = ""
            self._armed = True
        else:
            self._armed = False
        self._reset_fault = reset_fault
        self._target = target
        self._request = _StateRequest(target, self._cycle + 3, time.monotonic() + (
            timeout if timeout is not None else self.cfg.state_timeout))

    def poll_request(self) -> tuple[bool, str] | None:
        """Outcome of the state change started by :meth:`begin_request`: None while it runs, else (ok, message)."""
        r = self._request
        if r is None:
            return None
        want = STATE_WANT[r.target]
        if self._cycle >= r.first_cycle and all(s == want for s in self._state) and not self._halted:
            self._request = None
            self._reset_fault = False
            return True, f"all drives {want}"
        if time.monotonic() > r.deadline or not self._running:
            self._request = None
            self._reset_fault = False
            text = (f"state change to {r.target} timed out: "
                    + ", ".join(f"{a}={s}" for a, s in zip(self.names, self._state))
                    + (f"; faults: {'; '.join(self.faults())}" if self.faults() else ""))
            if self._running:
                self._add_fault("request", text)
            return False, text
        return None

    def _wait_request(self) -> None:
        while True:
            out = self.poll_request()
            if out is not None:
                if not out[0]:
                    raise DriveError(out[1])
                return
            time.sleep(0.005)

    def enable(self, timeout: float | None = None) -> None:
        """All six to OPERATION ENABLED (fault reset by a bit-7 edge when needed). Requires homing."""
        if not self.configured:
            raise RuntimeError("enable() before configure()")
        if not self.homed:
            raise RuntimeError("enable() before home(): no motion command is accepted before homing")
        self._change_state("enabled", True, timeout)

    def recover(self, timeout: float | None = None) -> None:
        """Fault reset of the faulted drives, clear the halt latch and re-enable all six."""
        if not self.homed:
            raise RuntimeError("recover() before home()")
        self._change_state("enabled", True, timeout)

    def disable(self, timeout: float | None = None) -> None:
        """All six to READY TO SWITCH ON (power stage off, brakes hold)."""
        self._change_state("ready", False, timeout)

    def _change_state(self, target: str, reset_fault: bool, timeout: float | None) -> None:
        if self._running:
            self.begin_request(target, reset_fault, timeout)
            self._wait_request()
            return
        if target == "enabled":
            with self._lock:
                self._faults.clear()
            self._halted = False
            self._halt_reason = ""
        self._sdo_state_machine(target, reset_fault)
        if target == "enabled":
            self._read_positions_sdo()
        self._target = target
        self._armed = target == "enabled"

    def halt(self, reason: str = "halt requested", timeout: float = 2.0) -> None:
        """Synchronized quick stop of all six (same cycle when running; SDO one after another otherwise).

        Running: returns once the cycle that latched the halt has sent the quick-stop controlwords (its entry is
        in :attr:`halt_log`), or after ``timeout``."""
        if self._running:
            logged = len(self.halt_log)
            already = self._halted
            self.request_halt(reason)
            deadline = time.monotonic() + timeout
            while not already and len(self.halt_log) == logged and time.monotonic() < deadline:
                self._cycle_event.wait(0.01)
                self._cycle_event.clear()
        else:
            self._latch_halt(reason)
            try:
                self._sdo_state_machine("halt", reset_fault=False)
            except DriveError as e:
                log.error("halt over SDO: %s", e)

    def request_halt(self, reason: str) -> None:
        """Ask the running cycle for a synchronized halt at its next SYNC; never blocks."""
        self._halt_request = reason

    def _latch_halt(self, reason: str) -> None:
        if not self._halted:
            self._halted = True
            self._halt_reason = reason
            self._halt_cycle = self._cycle
            log.warning("synchronized halt at cycle %d: %s", self._cycle, reason)

    def faults(self) -> list[str]:
        with self._lock:
            return list(self._faults.values())

    @property
    def halted(self) -> bool:
        return self._halted

    @property
    def halt_reason(self) -> str:
        return self._halt_reason

    @property
    def running(self) -> bool:
        return self._running

    @property
    def cycle(self) -> int:
        """Cycles completed by the running (or the last) run()."""
        return self._cycle

    # ------------------------------------------------------------------ the cycle
    def run(self, cycle_fn: Callable[[CycleFeedback], Optional[CycleCommand]] | None,
            stop_event: threading.Event, post_sync: PostSync | None = None) -> dict:
        """Own the SYNC period until ``stop_event`` is set; returns the timing statistics."""
        if not self.configured:
            raise RuntimeError("run() before configure()")
        if self._running:
            raise RuntimeError("run() is already active")
        cfg = self.cfg
        period_ns = self.timing.period_ns
        spin_ns = int(cfg.spin_margin * 1e9)
        self.timing.reset()
        self.realtime = self._enter_realtime()
        for ax in self.axes:
            ax.tpdo_seen = list(ax.tpdo_count)
            ax.missed_tpdo = 0
        self._silent_cycles = 0
        self._prev_pos_inc[:] = self._pos_inc
        self._sent_target_inc[:] = self._pos_inc
        self._stop_notifier()
        gc.collect()
        gc.freeze()
        old_switch = sys.getswitchinterval()
        if cfg.gil_switch_interval > 0:
            sys.setswitchinterval(cfg.gil_switch_interval)
        self._running = True
        mono = time.monotonic_ns
        sleep = time.sleep
        sync = self.network.sync
        deadline = mono() + period_ns
        first = True
        # The SYNC leaves at the absolute deadline; receive, cycle_fn and the RPDOs are done `lead` before it.
        # lead adapts to the p99 of that work (+0.1 ms), within [0.1 ms, max_lead x period].
        lead = int(min(cfg.max_lead * period_ns, max(1e5, cfg.initial_lead * period_ns)))
        lead_max = int(cfg.max_lead * period_ns)
        work_ns = np.zeros(256, dtype=np.int64)
        try:
            while not stop_event.is_set():
                now = _sleep_until(deadline - lead, spin_ns, mono, sleep)
                wake = now
                skipped = 0
                if now - deadline > period_ns:     # overran whole periods: drop them (counted as missed)
                    skipped = int((now - deadline) // period_ns)
                    self.timing.skipped += skipped
                    self.timing.missed += skipped
                    deadline += skipped * period_ns
                self._receive()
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
                _sleep_until(deadline, spin_ns, mono, sleep)   # RPDOs are out: release the SYNC at the deadline
                try:
                    sync.transmit()
                except (can.CanError, OSError) as e:
                    self._bus_failed(f"SYNC: {e}")
                t_sync = mono()
                self._heartbeat_tick(t_sync * 1e-9)
                self.timing.record(t_sync, t_sync - deadline, done - wake)
                if post_sync is not None:
                    post_sync(t_sync, t_sync - deadline, done - wake, skipped)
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
            self._start_notifier()
            gc.unfreeze()
            sys.setswitchinterval(old_switch)
            if self.realtime:
                try:
                    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
                except OSError:
                    pass
        return self.timing.stats()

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
                try:
                    vals = st.unpack_from(ax.tpdo_data[i])
                except struct.error:
                    self._add_fault(f"tpdo_len:{ax.name}", f"{ax.name}: TPDO {i + 1} of {len(ax.tpdo_data[i])} bytes, "
                                    f"expected {st.size} (mapping mismatch)")
                    got = False
                    continue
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
        fb = CycleFeedback(t=t, cycle=self._cycle, position=sc.inc_to_position(self._pos_inc),
                           velocity=sc.inc_to_velocity(self._vel_inc), force=sc.permille_to_force(self._torque_pm),
                           statusword=self._statusword.copy(), state=list(self._state), fresh=fresh,
                           faults=self.faults(), all_enabled=all(s == ds.OPERATION_ENABLED for s in self._state),
                           homed=self.homed, halted=self._halted,
                           following_error=(self._fe_inc / np.abs(sc.inc_per_m)) if self.has_following_error else None)
        self.last_feedback = fb
        return fb

    def _supervise(self, fresh: np.ndarray, first: bool) -> None:
        cfg = self.cfg
        sequencing = self._request is not None      # a reset / enable sequence: states lag by two cycles
        for k, ax in enumerate(self.axes):
            if ax.emcy_pending:
                pend, ax.emcy_pending = ax.emcy_pending, []
                for (_, code, reg, text) in pend:
                    self._add_fault(f"emcy:{ax.name}:{code:04X}", f"{ax.name}: EMCY 0x{code:04X} {text} "
                                    f"(error register 0x{reg:02X})")
            st = self._state[k]
            if sequencing:
                pass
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
        target = "halt" if self._halted else self._target
        qso = self._qso
        for k in range(self.n):
            cw = ds.next_controlword(self._state[k], target, int(self._cw[k]), self._reset_fault, int(qso[k]))
            if cw == ds.CW_ENABLE_OPERATION and cfg.mode == "ip" and self._state[k] == ds.OPERATION_ENABLED:
                cw |= ds.CW_BIT4
            self._cw[k] = cw
        if self._halted and (not self.halt_log or self.halt_log[-1]["cycle"] != self._halt_cycle):
            self.halt_log.append({"cycle": self._halt_cycle, "reason": self._halt_reason,
                                  "controlwords": [int(c) for c in self._cw], "sent_cycle": self._cycle})

    def _write_rpdos(self) -> None:
        values = {"controlword": self._cw, self._target_key: self._tgt,
                  "velocity_offset": self._vel_off, "torque_offset": self._trq_off}
        send = self.bus.send
        try:
            for i, st in enumerate(self._rpdo_structs):
                cols = [values[nm] for nm in self._rpdo_names[i]]
                for k, cob in enumerate(self._rpdo_cobs[i]):
                    send(can.Message(arbitration_id=cob, is_extended_id=False,
                                     data=st.pack(*[int(c[k]) for c in cols])))
        except (can.CanError, OSError) as e:
            self._bus_failed(f"RPDO send: {e}")
        self._sent_target_inc[:] = self._tgt

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self) -> list[dict]:
        """diagnostic_msgs/DiagnosticStatus-like dicts: one per drive plus one for the bus."""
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
                "error_control": ax.facts.error_control if ax.facts else "?",
                "units": ax.facts.units if ax.facts else "?",
                "quick_stop_option": str(int(self._qso[k])),
                "workarounds": "; ".join(ax.facts.notes) if ax.facts and ax.facts.notes else "none",
                "emcy_history": "; ".join(f"0x{c:04X} {t}" for (_, c, _, t) in list(ax.emcy)[-8:]) or "none",
            }
            out.append({"name": ax.name, "hardware_id": f"canopen node {ax.node_id}",
                        "level": level, "message": "; ".join(mine) if mine else st, "values": values})
        bvals = {"bus": self.cfg.bus.describe(), "bus_load_percent": f"{100 * self.budget.load:.1f}",
                 "bus_load_max_percent": f"{100 * self.budget.max_load:.0f}",
                 "cycle_period_ms": f"{self.cfg.cycle_period * 1e3:g}", "homed": str(self.homed),
                 "halted": str(self._halted), "halt_reason": self._halt_reason or "none",
                 "transport_error": self.bus_error or "none"}
        out.append({"name": "bus", "hardware_id": f"can bus {self.cfg.bus.interface} {self.cfg.bus.channel}",
                    "level": 2 if (self._halted or self.bus_error) else 0,
                    "message": ("halted: " + self._halt_reason) if self._halted else "ok", "values": bvals})
        return out

    # ------------------------------------------------------------------ teardown
    def shutdown(self, deadline_s: float | None = None) -> None:
        """Disable the drives (best effort), stop the heartbeats and close the bus.

        Bounded: each SDO gets ``SHUTDOWN_SDO_TIMEOUT`` and one retry (canopen 2.4.1 retries forever with
        MAX_RETRIES = 0), and the whole shutdown gives up on the drives after ``deadline_s`` (default 1 s per
        drive).
        """
        if self._running:
            raise RuntimeError("shutdown() while run() is active: set its stop_event first")
        t_end = time.monotonic() + (deadline_s if deadline_s is not None else 1.0 * self.n)
        if self.configured:
            for k in range(self.n):
                if self.axes[k].lost or time.monotonic() > t_end:
                    continue                          # a drive that is gone would only cost SDO timeouts
                sdo = self.nodes[k].sdo
                sdo.MAX_RETRIES = 1
                sdo.RESPONSE_TIMEOUT = min(SHUTDOWN_SDO_TIMEOUT, max(0.05, t_end - time.monotonic()))
                try:
                    self.sdo.write(k, ds.CONTROLWORD, None, ds.CW_SHUTDOWN)
                except DriveError as e:
                    log.warning("shutdown: %s", e)
        self.configured = False
        self._service_stop.set()
        self._service.join(2.0)
        self._stop_notifier()
        if self._own_bus:
            try:
                self.bus.shutdown()
            except Exception as e:  # noqa: BLE001
                log.debug("bus shutdown: %s", e)

    def __enter__(self) -> "DriveMaster":
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()


def _sleep_until(target_ns: int, spin_ns: int, mono: Callable[[], int], sleep: Callable[[float], None]) -> int:
    """Sleep until ``target_ns`` (monotonic): coarse sleep, then the last ``spin_ns`` yielding; returns now."""
    while True:
        now = mono()
        rem = target_ns - now
        if rem <= 0:
            return now
        sleep((rem - spin_ns) * 1e-9 if rem > spin_ns else 0)
