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

import logging
import threading
import time
from typing import Callable, Optional

import can
import canopen
import numpy as np

from . import cia301 as co
from . import cia402 as ds
from .budget import BusBudget, BusBudgetError, bus_budget, check_budget  # noqa: F401  (BusBudgetError re-exported)
from .config import DriveConfig
from .cycle import CycleCommand, CycleFeedback, CycleTiming, DriveError
from .cycle_clock import CycleClock
from .diagnostics import drive_diagnostics
from .error_control import DriveLink, ErrorControl
from .process_image import ProcessImage
from .sdo_setup import DriveSetup, SdoAccess
from .sequencer import Sequencer
from .transport import open_bus

log = logging.getLogger("hexaglide_drivers.master")

__all__ = ["DriveMaster", "CycleFeedback", "CycleCommand", "BusBudgetError", "DriveError", "CycleTiming"]

NMT_OPERATIONAL = co.NMT_OPERATIONAL
NMT_PRE_OPERATIONAL = co.NMT_PRE_OPERATIONAL
NMT_NAMES = co.NMT_STATE_NAMES
NOTIFIER_CYCLE = 0.05          # [s] canopen notifier poll: bounds how long pausing it for run() takes
SHUTDOWN_SDO_TIMEOUT = 0.3     # [s] per SDO transfer during shutdown (a silent drive costs at most ~2x this)

#: called after each SYNC with (sync time, lateness, wake -> RPDO time, deadlines skipped) [ns]
PostSync = Callable[[int, int, int, int], None]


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
        self.axes = [DriveLink(name, nid, len(cfg.tpdo)) for name, nid in zip(self.names, cfg.node_ids)]
        self._lock = threading.RLock()
        self.image = ProcessImage(cfg, self.axes)    # TPDO values in, RPDO values out (drive units)
        self.errors = ErrorControl(cfg, self.bus, self.network, self.axes, self._add_fault, self._bus_failed)
        self._qso = np.full(self.n, cfg.quick_stop_option)   # the quick stop option each drive holds
        # --- state
        self.configured = False
        self.homed = False
        self._running = False
        self._cycle = 0
        self.seq = Sequencer()                # target state and request of the cycle's CiA 402 sequencing
        self._halted = False
        self._halt_reason = ""
        self._halt_cycle = -1
        self._halt_request: str | None = None
        self._faults: dict[str, str] = {}     # key -> text (latched until recover)
        self._cycle_event = threading.Event()
        z = np.zeros(self.n)
        self._cmd_pos = z.copy()
        self._cmd_vel = z.copy()
        self._cmd_force = z.copy()
        self._have_cmd = False
        self.last_feedback: CycleFeedback | None = None
        self.halt_log: list[dict] = []        # every synchronized halt: cycle, reason, commanded controlwords
        self.realtime = False                 # the last run() got SCHED_FIFO
        self.lead_ns = 0                      # current compute lead before the SYNC deadline [ns]
        self.bus_error = ""                   # the last send/receive error of the transport ('' = healthy)
        self._silent_cycles = 0               # consecutive cycles without any received frame
        # --- receive + background service (error control while the cycle is not running)
        self._start_notifier()
        self.errors.attach(self.nodes)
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

    def _receive(self) -> None:
        """Every frame received since the last cycle into the process image; a transport gone silent is a fault."""
        got = 0
        try:
            got = self.image.receive(self.bus, self.network.notify)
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
        """Error control (heartbeat, node guarding, the drives' watch) - the service thread or the cycle."""
        self.errors.tick(now, self.configured)

    @property
    def lost_detected_at(self) -> float | None:
        """Monotonic time the last loss of a drive's heartbeat / guarding answers was detected."""
        return self.errors.lost_detected_at

    @property
    def lost_last_heartbeat(self) -> float | None:
        """... and the time of that drive's last heartbeat / guarding answer."""
        return self.errors.lost_last_heartbeat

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
        self.configured = self.homed = self._halted = False
        self.seq.settled("disabled")
        self.bus_error = ""
        with self._lock:
            self._faults.clear()
        self.scaling = self.setup.bring_up(self.errors, self.axes)
        self._qso = self.setup.quick_stop_options()
        self._refresh_states_sdo()
        self._read_positions_sdo()
        self.configured = True
        log.info("configured %d drives: %s", self.n, ", ".join(f"{a}={s}" for a, s in zip(self.names, self.image.state)))
        return budget

    def _refresh_states_sdo(self) -> None:
        sw, states = self.setup.read_states()
        self.image.statusword[:] = sw
        self.image.state = states

    def _read_positions_sdo(self) -> None:
        self.image.positions_read(self.setup.read_positions())

    def _sdo_state_machine(self, target: str, reset_fault: bool) -> None:
        sw, states = self.setup.state_machine(target, reset_fault, self.image.cw)
        self.image.statusword[:] = sw
        self.image.state = states

    def home(self) -> None:
        """Homing per config: absolute (read + check, no motion) or the drives' homing mode (0x6098)."""
        if not self.configured:
            raise RuntimeError("home() before configure()")
        if self._running:
            raise RuntimeError("home() while run() is active: home before starting the cycle")
        cfg = self.cfg
        if cfg.homing.method == "absolute":
            self._read_positions_sdo()
            lam = self.scaling.inc_to_position(self.image.pos)
            self.setup.check_absolute_positions(lam)
            self.homed = True
            log.info("homed (absolute encoders): lambda = %s m", np.array2string(lam, precision=4))
            return
        self.setup.home_with_drives(self.image.cw)
        self._refresh_states_sdo()
        self._read_positions_sdo()
        self.homed = True
        log.info("homed (drive method %d)", cfg.homing.drive_method)

    # ------------------------------------------------------------------ state changes
    def begin_request(self, target: str, reset_fault: bool, timeout: float | None = None) -> None:
        """Start a state change of all drives that the running cycle sequences; never blocks.

        ``target`` is enabled | ready | switched_on | disabled. Poll :meth:`poll_request` for the outcome.
        """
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
        self.seq.begin(target, reset_fault, self._cycle, timeout if timeout is not None else self.cfg.state_timeout)

    def poll_request(self) -> tuple[bool, str] | None:
        """Outcome of the state change started by :meth:`begin_request`: None while it runs, else (ok, message)."""
        out = self.seq.poll(self.image.state, self._cycle, self._halted, self._running)
        if out is None or out[0]:
            return out
        text = (out[1] + ": " + ", ".join(f"{a}={s}" for a, s in zip(self.names, self.image.state))
                + (f"; faults: {'; '.join(self.faults())}" if self.faults() else ""))
        if self._running:
            self._add_fault("request", text)
        return False, text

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
        self.seq.settled(target)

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
        """Own the SYNC period until ``stop_event`` is set; returns the timing statistics (cycle_clock.py)."""
        if not self.configured:
            raise RuntimeError("run() before configure()")
        if self._running:
            raise RuntimeError("run() is already active")
        for ax in self.axes:
            ax.tpdo_seen = list(ax.tpdo_count)
            ax.missed_tpdo = 0
        self._silent_cycles = 0
        self.image.positions_read(self.image.pos)
        self._stop_notifier()
        self._running = True
        mono = time.monotonic_ns
        sync = self.network.sync
        first = True
        try:
            with CycleClock(self.cfg, self.timing) as clock:
                self.realtime = clock.realtime
                while not stop_event.is_set():
                    wake, skipped = clock.wake()
                    self._receive()
                    fb = self._read_feedback(clock.deadline * 1e-9, first)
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
                    clock.release()                    # RPDOs are out: the SYNC leaves at the deadline
                    try:
                        sync.transmit()
                    except (can.CanError, OSError) as e:
                        self._bus_failed(f"SYNC: {e}")
                    t_sync = mono()
                    self._heartbeat_tick(t_sync * 1e-9)
                    late = t_sync - clock.deadline
                    clock.record(t_sync, done, wake)
                    if post_sync is not None:
                        post_sync(t_sync, late, done - wake, skipped)
                    self.lead_ns = clock.lead
                    self._cycle += 1
                    self._cycle_event.set()
        finally:
            self._running = False
            self._start_notifier()
        return self.timing.stats()

    def _read_feedback(self, t: float, first: bool) -> CycleFeedback:
        img, sc = self.image, self.scaling
        fresh = np.zeros(self.n, dtype=bool)
        for k, ax in enumerate(self.axes):
            got, errors = img.decode(k, self.cfg.cycle_period)
            for text in errors:
                self._add_fault(f"tpdo_len:{ax.name}", text)
            fresh[k] = got
            if got:
                ax.missed_tpdo = 0
            elif not first:
                ax.missed_tpdo += 1
        self._supervise(fresh, first)
        fb = CycleFeedback(t=t, cycle=self._cycle, position=sc.inc_to_position(img.pos),
                           velocity=sc.inc_to_velocity(img.vel), force=sc.permille_to_force(img.torque),
                           statusword=img.statusword.copy(), state=list(img.state), fresh=fresh,
                           faults=self.faults(), all_enabled=all(s == ds.OPERATION_ENABLED for s in img.state),
                           homed=self.homed, halted=self._halted,
                           following_error=(img.fe / np.abs(sc.inc_per_m)) if img.has_following_error else None)
        self.last_feedback = fb
        return fb

    def _supervise(self, fresh: np.ndarray, first: bool) -> None:
        cfg, img = self.cfg, self.image
        sequencing = self.seq.request is not None   # a reset / enable sequence: states lag by two cycles
        for k, ax in enumerate(self.axes):
            if ax.emcy_pending:
                pend, ax.emcy_pending = ax.emcy_pending, []
                for (_, code, reg, text) in pend:
                    self._add_fault(f"emcy:{ax.name}:{code:04X}", f"{ax.name}: EMCY 0x{code:04X} {text} "
                                    f"(error register 0x{reg:02X})")
            st = img.state[k]
            if sequencing:
                pass
            elif st == ds.FAULT or st == ds.FAULT_REACTION:
                self._add_fault(f"state:{ax.name}", f"{ax.name}: drive in {st} (statusword 0x{int(img.statusword[k]):04X})")
            elif self.seq.armed and st == ds.QUICK_STOP_ACTIVE and not self._halted:
                self._add_fault(f"state:{ax.name}", f"{ax.name}: drive quick-stopped on its own")
            if self.seq.armed and ax.hb_state is not None and ax.hb_state != NMT_OPERATIONAL:
                self._add_fault(f"nmt:{ax.name}", f"{ax.name}: NMT state {NMT_NAMES.get(ax.hb_state, ax.hb_state)}")
            if ax.missed_tpdo >= cfg.max_missed_tpdo:
                self._add_fault(f"tpdo:{ax.name}", f"{ax.name}: no TPDO for {ax.missed_tpdo} cycles")
            if fresh[k] and self.seq.armed and not first:
                step = abs(img.pos[k] - img.prev_pos[k]) / abs(self.scaling.inc_per_m[k])
                lim = cfg.max_command_step_factor * cfg.max_velocity[k] * cfg.cycle_period + cfg.following_error_window[k]
                if step > lim:
                    self._add_fault(f"jump:{ax.name}", f"{ax.name}: implausible position step {step * 1e3:.2f} mm "
                                    f"in one cycle (> {lim * 1e3:.2f} mm)")
                    img.pos[k] = img.prev_pos[k]     # reject the sample, keep the last plausible one
                    if not img.has_velocity_actual:
                        img.vel[k] = 0.0
        if self._halt_request is not None:
            self._latch_halt(self._halt_request)
            self._halt_request = None
        if self._faults and not self._halted and (self.seq.armed or self.seq.target == "enabled"):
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
        motion = (self.homed and fb.all_enabled and not self._halted and self.seq.target == "enabled"
                  and self._have_cmd)
        sc, img = self.scaling, self.image
        if motion:
            pos = np.clip(self._cmd_pos, cfg.position_min, cfg.position_max)
            tgt = sc.position_to_inc(pos)
            step = np.abs(tgt - img.sent) / np.abs(sc.inc_per_m)
            lim = cfg.max_command_step_factor * cfg.max_velocity * cfg.cycle_period
            if np.any(step > lim):
                k = int(np.argmax(step - lim))
                self._add_fault("command_step", f"{self.names[k]}: command step {step[k] * 1e3:.2f} mm > "
                                f"{lim[k] * 1e3:.2f} mm per cycle (start from the feedback position)")
                self._latch_halt(self.faults()[-1])
                motion = False
        if motion:
            img.tgt[:] = tgt
            img.vel_off[:] = sc.velocity_to_inc(np.clip(self._cmd_vel, -cfg.max_velocity, cfg.max_velocity))
            img.trq_off[:] = sc.force_to_permille(np.clip(self._cmd_force, -cfg.max_force, cfg.max_force))
        else:
            # hold, no feed-forward: an enabled drive keeps its last target (never chase a possibly glitched
            # measurement); a drive that is not enabled tracks its actual position so enabling starts there
            oe = np.array([s == ds.OPERATION_ENABLED for s in img.state])
            img.tgt[:] = np.where(oe, img.sent, img.pos)
            img.vel_off[:] = 0
            img.trq_off[:] = 0
        self.seq.controlwords(img.state, img.cw, self._halted, self._qso, cfg.mode == "ip")
        if self._halted and (not self.halt_log or self.halt_log[-1]["cycle"] != self._halt_cycle):
            self.halt_log.append({"cycle": self._halt_cycle, "reason": self._halt_reason,
                                  "controlwords": [int(c) for c in img.cw], "sent_cycle": self._cycle})

    def _write_rpdos(self) -> None:
        try:
            self.image.send(self.bus)
        except (can.CanError, OSError) as e:
            self._bus_failed(f"RPDO send: {e}")

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self) -> list[dict]:
        """diagnostic_msgs/DiagnosticStatus-like dicts: one per drive plus one for the bus (diagnostics.py)."""
        return drive_diagnostics(self)

    @property
    def armed(self) -> bool:
        """Drive states are supervised (an enable was requested and not revoked)."""
        return self.seq.armed

    @property
    def quick_stop_options(self) -> np.ndarray:
        """The quick stop option code 0x605A each drive holds (configured, or the fallback it accepted)."""
        return self._qso

    # ------------------------------------------------------------------ teardown
    def shutdown(self, deadline_s: float | None = None) -> None:
        """Disable the drives (best effort), release their watch over the master, stop the heartbeats and close
        the bus. Releasing the watch (heartbeat consumer 0x1016 / life guarding 0x100C set to 0) after the
        disable keeps a deliberate exit from tripping every drive's abort connection reaction (0x6007) and EMCY
        0x8130; the next configure() arms it again. A master that dies without shutdown() still trips it.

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
                    self.setup.release_watch(k)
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
