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

The master keeps the bus, the loop and the state-change API; the objects with state of their own live beside it:
the process image (``process_image.py``), the CiA 402 sequencer (``sequencer.py``), the latched faults, the halt
latch and the cycle's checks (``supervision.py``), the last valid command and its limits (``command_gate.py``),
error control (``error_control.py``) and the SYNC clock (``cycle_clock.py``).
"""
from __future__ import annotations

import logging
import threading
import time
from typing import Callable, Optional

import can
import canopen
import numpy as np

from . import cia402 as ds
from .budget import BusBudget, BusBudgetError, bus_budget, check_budget  # noqa: F401  (BusBudgetError re-exported)
from .command_gate import CommandGate
from .config import DriveConfig
from .cycle import CycleCommand, CycleFeedback, CycleTiming, DriveError
from .cycle_clock import CycleClock
from .diagnostics import drive_diagnostics
from .error_control import DriveLink, ErrorControl
from .process_image import ProcessImage
from .sdo_setup import DriveSetup, SdoAccess
from .sequencer import Sequencer
from .supervision import Supervision
from .transport import open_bus

log = logging.getLogger("hexaglide_drivers.master")

__all__ = ["DriveMaster", "CycleFeedback", "CycleCommand", "BusBudgetError", "DriveError", "CycleTiming"]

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
        self.image = ProcessImage(cfg, self.axes)    # TPDO values in, RPDO values out (drive units)
        self.supervision = Supervision(cfg)          # latched faults, halt latch, the cycle's checks
        self.gate = CommandGate(cfg, self.names)     # the last valid command, its way into the RPDOs
        self.errors = ErrorControl(cfg, self.bus, self.network, self.axes, self.supervision.add_fault,
                                   self._bus_failed)
        self._qso = np.full(self.n, cfg.quick_stop_option)   # the quick stop option each drive holds
        # --- state
        self.configured = False
        self.homed = False
        self._running = False
        self._cycle = 0
        self.seq = Sequencer()                # target state and request of the cycle's CiA 402 sequencing
        self._cycle_event = threading.Event()
        self.last_feedback: CycleFeedback | None = None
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
        self.supervision.add_fault("bus", f"CAN transport failed ({why})")

    # ------------------------------------------------------------------ heartbeats
    def _service_loop(self) -> None:
        tick = min(self.cfg.master_heartbeat_period, self.cfg.heartbeat_period / 4.0, 0.025)
        while not self._service_stop.wait(tick):
            if not self._running:                 # while running, the cycle does this itself
                self.errors.tick(time.monotonic(), self.configured)   # heartbeat, guarding, the drives' watch

    @property
    def lost_detected_at(self) -> float | None:
        """Monotonic time the last loss of a drive's heartbeat / guarding answers was detected."""
        return self.errors.lost_detected_at

    @property
    def lost_last_heartbeat(self) -> float | None:
        """... and the time of that drive's last heartbeat / guarding answer."""
        return self.errors.lost_last_heartbeat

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
        self.configured = self.homed = self.supervision.halted = False
        self.seq.settled("disabled")
        self.bus_error = ""
        self.supervision.clear()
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
            self.supervision.rearm(self.axes)
        self.seq.begin(target, reset_fault, self._cycle, timeout if timeout is not None else self.cfg.state_timeout)

    def poll_request(self) -> tuple[bool, str] | None:
        """Outcome of the state change started by :meth:`begin_request`: None while it runs, else (ok, message)."""
        out = self.seq.poll(self.image.state, self._cycle, self.supervision.halted, self._running)
        if out is None or out[0]:
            return out
        text = (out[1] + ": " + ", ".join(f"{a}={s}" for a, s in zip(self.names, self.image.state))
                + (f"; faults: {'; '.join(self.faults())}" if self.faults() else ""))
        if self._running:
            self.supervision.add_fault("request", text)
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
            self.supervision.rearm()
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
            already = self.supervision.halted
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
        self.supervision.halt_request = reason

    def _latch_halt(self, reason: str) -> None:
        self.supervision.latch_halt(reason, self._cycle)

    def faults(self) -> list[str]:
        return self.supervision.faults()

    @property
    def halted(self) -> bool:
        return self.supervision.halted

    @property
    def halt_reason(self) -> str:
        return self.supervision.halt_reason

    @property
    def halt_log(self) -> list[dict]:
        """Every synchronized halt: cycle, reason, the controlwords sent and the cycle that sent them."""
        return self.supervision.halt_log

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
                            self.supervision.add_fault("cycle_fn", f"cycle function raised {type(e).__name__}: {e}")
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
                    self.errors.tick(t_sync * 1e-9, self.configured)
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
                self.supervision.add_fault(f"tpdo_len:{ax.name}", text)
            fresh[k] = got
            if got:
                ax.missed_tpdo = 0
            elif not first:
                ax.missed_tpdo += 1
        self.supervision.check(self.axes, img, sc, self.seq, fresh, first, self._cycle)
        fb = CycleFeedback(t=t, cycle=self._cycle, position=sc.inc_to_position(img.pos),
                           velocity=sc.inc_to_velocity(img.vel), force=sc.permille_to_force(img.torque),
                           statusword=img.statusword.copy(), state=list(img.state), fresh=fresh,
                           faults=self.faults(), all_enabled=all(s == ds.OPERATION_ENABLED for s in img.state),
                           homed=self.homed, halted=self.supervision.halted,
                           following_error=(img.fe / np.abs(sc.inc_per_m)) if img.has_following_error else None)
        self.last_feedback = fb
        return fb

    def _apply_command(self, cmd: CycleCommand | None, fb: CycleFeedback) -> None:
        sup, img = self.supervision, self.image
        if cmd is not None:
            invalid = self.gate.take(cmd)
            if invalid is not None:
                sup.add_fault("command", f"invalid cycle command ({invalid}): {cmd!r}"[:300])
                self._latch_halt(f"invalid cycle command ({invalid})")
        motion = (self.homed and fb.all_enabled and not sup.halted and self.seq.target == "enabled"
                  and self.gate.have_command)
        refused = self.gate.write(img, self.scaling, motion)
        if refused is not None:
            sup.add_fault("command_step", refused)
            self._latch_halt(self.faults()[-1])
        self.seq.controlwords(img.state, img.cw, sup.halted, self._qso, self.cfg.mode == "ip")
        sup.log_halt(img.cw, self._cycle)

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
