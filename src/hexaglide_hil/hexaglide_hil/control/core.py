"""The real-time core: the drive master's SYNC cycle and the controller, in a process without rclpy.

Started by the ``controller`` node (:mod:`hexaglide_hil.control.controller_node`) as its child; it shares nothing
with the node but the channels of :mod:`hexaglide_hil.control.channels`. One cycle, owned by the SYNC period::

    read the TPDOs (DriveMaster) -> commands + latest setpoint from the adapter -> Controller.cycle (supervisor,
    ruckig, FK, inverse dynamics, hard per-cycle limits) -> RPDOs -> SYNC -> the cycle's record to the adapter

Long requests (arm, recover, home, shutdown) are sequenced across cycles and their outcome goes out in the status;
the cycle never waits for the adapter. If the adapter stops beating or exits, the core soft-parks, disables the
drives and exits with code 4 (the drives quick-stop by themselves when the core dies: SYNC and heartbeat loss).

    python -m hexaglide_hil.control.core --shm /dev/shm/... --controller-params JSON --drive-config drives.yaml
"""
from __future__ import annotations

import argparse
import ctypes
import json
import logging
import math
import os
import signal
import sys
import threading
import time

import can
import numpy as np

from hexaglide_drivers.config import load_drive_config, parse_overrides
from hexaglide_drivers.cycle import CycleCommand, CycleFeedback, DriveError
from hexaglide_drivers.master import DriveMaster
from hexaglide_drivers.rt_process import EXIT_PEER_LOST, ParentWatch, attach_child
from hexaglide_drivers.shm import LEVELS, push_text
from hexaglide_drivers.transport import TransportError
from hexaglide_kinematics import hermite5, load_robot, warmup
from hexaglide_kinematics.clock_offset import ClockOffset
from hexaglide_kinematics.configio import ConfigError
from hexaglide_kinematics.ros_node import unflatten

from . import channels as ch
from .controller import DISARMED, ESTOP, FAULT, MOVING_STATES, PARKED, STATE_CODE, Controller
from .controller_config import ControllerConfig
from .setpoints import FEEDFORWARD_MODES, SetpointReader

log = logging.getLogger("hexaglide_hil.core")

EXIT_OK, EXIT_CONFIG, EXIT_FAILED = 0, 2, 3
TEXT_STATUS_PERIOD = 0.25       # [s] JSON status (reasons, faults, drive diagnostics)
MCL_CURRENT, MCL_FUTURE = 1, 2


class _Job:
    """A command that takes several cycles: its id, kind and stage."""

    def __init__(self, cid: int, kind: str, stage: str, deadline: float = math.inf):
        self.id, self.kind, self.stage, self.deadline = cid, kind, stage, deadline


class SyncClock:
    """The controller's clock: the wall-clock time of the SYNC the cycle's command goes out with (the cycle's
    deadline, ``CycleFeedback.t`` on time.monotonic), not the moment the cycle happens to run.

    The master wakes an adaptive lead (0.1 ms .. max_lead x period, re-tuned every 256 cycles) before the deadline
    and the receive / decode work before the controller varies by up to a millisecond, while the SYNC itself leaves
    on the deadline grid. Sampling the setpoint at the wake-up time moved each cycle's target along the trajectory
    by that jitter; 0.1 ms of it already asks ruckig for more than the jerk limit in one cycle, so the generator left
    the exact (fast) path and its jerk-limited corrections put several m/s^2 of acceleration noise, i.e. hundreds of
    newtons of force feedforward at 5-125 Hz, into the command (docs/identification.md, "The mock's chatter")."""

    def __init__(self) -> None:
        self._wall = ClockOffset(time.time)
        self.t: float | None = None

    def set(self, deadline_mono: float) -> None:
        self._wall.update()
        self.t = self._wall.to_other(deadline_mono)

    def __call__(self) -> float:
        return self.t if self.t is not None else time.time()


class Core:
    """The real-time core's state: master, controller, channels, the command in progress."""

    def __init__(self, region, ctl: Controller, master: DriveMaster, park_timeout: float, adapter_timeout: float,
                 clock: SyncClock | None = None):
        self.region = region
        self.ctl = ctl
        self.clock = clock                         # the controller's clock, set to each cycle's SYNC time
        self.master = master
        self.park_timeout = park_timeout
        self.setpoints = SetpointReader(region["setpoint"])
        self.commands = region["commands"]
        self.records = region["records"]
        self.status_slot = region["status"]
        self.text_slot = region["status_text"]
        self.log_ring = region["log"]
        self.replies = region["replies"]
        self.beat = region["child_beat"]
        self.watch = ParentWatch(region["parent_beat"], adapter_timeout)
        self.row = np.zeros(ch.RECORD_WIDTH)
        self.status = np.zeros(ch.STATUS_SIZE)
        self.phase = "starting"
        self.job: _Job | None = None
        self.stop_event = threading.Event()
        self.home_request: int | None = None       # a home command that needs the cycle stopped (SDO homing)
        self.reboot_request: int | None = None     # a recover after the CAN transport failed: re-boot the bus
        self.exit_code = EXIT_OK
        self.done_id, self.done_ok, self.done_msg = 0, True, ""
        self.boot_error = ""
        self.boot_attempts = 0
        self.peer_lost = ""
        self._next_text = 0.0
        self._text_state = ""                     # the controller state the last text status was written in
        self.terminate = ""                       # set by SIGTERM: park, disable, stop

    def request_terminate(self, why: str) -> None:
        """From a signal handler: shut down at the next cycle (or leave the boot loop)."""
        self.terminate = why

    # -------------------------------------------------------------------- commands
    def _finish(self, cid: int, ok: bool, msg: str) -> None:
        self.done_id, self.done_ok, self.done_msg = cid, ok, msg
        if cid:
            ch.push_reply(self.replies, cid, ok, msg)
        (log.info if ok else log.warning)("command %d: %s", cid, msg)

    def _start_shutdown(self, cid: int, why: str) -> None:
        if self.job is not None and self.job.kind == "shutdown":
            return
        if self.job is not None:
            self._finish(self.job.id, False, f"cancelled: {why}")
        log.warning("shutdown: %s", why)
        if self.ctl.state in MOVING_STATES or self.ctl.state in ("waiting", "holding"):
            self.ctl.park()
        self.job = _Job(cid, "shutdown", "parking", time.monotonic() + self.park_timeout)

    def _command(self, cid: int, name: str, arg: float, fb: CycleFeedback) -> None:
        ctl, master = self.ctl, self.master
        busy = self.job is not None and self.job.kind == "shutdown"
        if name == "estop":
            if self.job is not None and self.job.kind in ("arm", "recover"):
                self._finish(self.job.id, False, "cancelled by e-stop")
                self.job = None
            ctl.estop()
            master.request_halt("e-stop")
            self._finish(cid, True, "quick stop of all drives")
        elif name == "shutdown":
            self._start_shutdown(cid, "requested by the adapter")
        elif busy:
            self._finish(cid, False, "shutting down")
        elif name == "disarm":
            self._finish(cid, *ctl.disarm())
        elif name == "park":
            ctl.park()
            self._finish(cid, True, "parking")
        elif name == "feedforward":
            ctl.set_feedforward(FEEDFORWARD_MODES[int(arg)])
            self._finish(cid, True, f"feedforward {ctl.feedforward}")
        elif self.job is not None:
            self._finish(cid, False, f"busy with {self.job.kind}")
        elif name == "arm":
            if not fb.homed:
                self._finish(cid, False, "not homed: call home first")
            elif ctl.state in (ESTOP, FAULT):
                self._finish(cid, False, f"in {ctl.state}: recover first")
            elif fb.all_enabled:
                self._finish(cid, *ctl.arm(fb))
            else:
                master.begin_request("enabled", True)
                self.job = _Job(cid, "arm", "enabling")
        elif name == "recover":
            if master.bus_error:
                self.reboot_request = cid        # the transport failed: reopen it, configure the drives again
                self.stop_event.set()
            elif not fb.homed:
                self._finish(cid, False, "not homed: call home first")
            else:
                master.begin_request("enabled", True)
                self.job = _Job(cid, "recover", "enabling")
        elif name == "home":
            if master.homed:
                self._finish(cid, True, "homed")
            elif ctl.state not in (DISARMED, FAULT, ESTOP):
                self._finish(cid, False, f"cannot home while {ctl.state}: disarm first")
            else:
                self.home_request = cid          # SDO homing: the cycle stops, homes, starts again
                self.stop_event.set()

    def _advance_job(self, fb: CycleFeedback) -> None:
        job, ctl, master = self.job, self.ctl, self.master
        if job is None:
            return
        if job.stage == "enabling":
            out = master.poll_request()
            if out is None:
                return
            ok, msg = out
            self.job = None
            if not ok:
                self._finish(job.id, False, f"enable failed: {msg}")
            elif job.kind == "arm":
                self._finish(job.id, *ctl.arm(fb))
            else:
                ctl.recover()
                self._finish(job.id, True, "recovered: arm again")
        elif job.stage == "parking":
            if ctl.state in (PARKED, ESTOP, FAULT, DISARMED) or not fb.all_enabled:
                job.stage = "disabling"
                if fb.all_enabled or any(s != "SWITCH ON DISABLED" for s in fb.state):
                    master.begin_request("ready", False, timeout=3.0)
                else:
                    job.stage = "done"
            elif time.monotonic() > job.deadline:
                master.request_halt("soft park did not complete")
                ctl.estop()
                job.stage = "disabling"
                master.begin_request("ready", False, timeout=3.0)
        elif job.stage == "disabling":
            if master.poll_request() is not None:
                job.stage = "done"
        if job.stage == "done":
            self._finish(job.id, True, "drives disabled, core stopping")
            self.stop_event.set()
            self.phase = "stopping"

    # -------------------------------------------------------------------- the cycle
    def cycle(self, fb: CycleFeedback) -> CycleCommand:
        """read commands and the latest setpoint -> Controller.cycle -> record row (timing after the SYNC)."""
        why = self.watch.lost()
        if why and not self.peer_lost:
            self.peer_lost = why
            self.exit_code = EXIT_PEER_LOST
            self._start_shutdown(0, why)
        if self.terminate:
            self._start_shutdown(0, self.terminate)
        for cid, code, arg, _ in self.commands.pop(8):
            self._command(int(cid), ch.COMMANDS[int(code) - 1], arg, fb)
        if self.clock is not None:
            self.clock.set(fb.t)
        self._advance_job(fb)
        got = self.setpoints.poll()
        if got is not None and self.ctl.accept(*got):
            self.setpoints.commit()
        cmd = self.ctl.cycle(fb)
        ch.pack_record(self.ctl.record, fb, self.row)
        return cmd

    def post_sync(self, sync_ns: int, late_ns: int, io_ns: int, skipped: int) -> None:
        """After the SYNC: the record, the status and the log lines go out; the core beats."""
        ch.pack_timing(self.row, io_ns, late_ns, sync_ns, skipped, time.time())
        self.records.push(self.row)
        self.write_status()
        self.beat.tick(sync_ns)
        if self.ctl.state != self._text_state:          # a state change: its reason goes out at once
            self._text_state = self.ctl.state
            self._next_text = 0.0
        if sync_ns * 1e-9 >= self._next_text:
            self._next_text = sync_ns * 1e-9 + TEXT_STATUS_PERIOD
            self.write_text_status()

    # -------------------------------------------------------------------- status
    def write_status(self) -> None:
        ctl, m, s = self.ctl, self.master, self.status
        fb = m.last_feedback
        s[:] = (ch.PHASES.index(self.phase), STATE_CODE[ctl.state], m.homed, fb.all_enabled if fb else 0,
                FEEDFORWARD_MODES.index(ctl.feedforward), ctl.violations, ctl.gen.failures, m.realtime, m.halted,
                self.done_id, self.done_ok, m.configured, m.cycle, self.records.dropped, m.cfg.cycle_period,
                self.boot_attempts)
        self.status_slot.write(s)

    def write_text_status(self) -> None:
        ctl, m = self.ctl, self.master
        while ctl.events:
            t, text = ctl.events.popleft()
            push_text(self.log_ring, LEVELS["INFO"], f"controller: {text}")
        text = {"reason": ctl.reason, "halt_reason": m.halt_reason, "faults": m.faults(),
                "boot_error": self.boot_error, "command_message": self.done_msg,
                "supervisor": dict(ctl.supervisor.counters), "peer_lost": self.peer_lost,
                "drives": m.diagnostics(), "lead_ms": m.lead_ns * 1e-6, "pid": os.getpid()}
        ch.write_text(self.text_slot, ch.dumps(text))

    # -------------------------------------------------------------------- outside the cycle
    def idle(self, seconds: float) -> bool:
        """Serve commands, status and liveness while the cycle is not running; False when told to stop."""
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            why = self.watch.lost()
            if why:
                self.peer_lost, self.exit_code = why, EXIT_PEER_LOST
                return False
            if self.terminate:
                return False
            for cid, code, arg, _ in self.commands.pop(8):
                name = ch.COMMANDS[int(code) - 1]
                if name == "shutdown":
                    self._finish(int(cid), True, "core stopping")
                    return False
                self._finish(int(cid), False, f"{name}: drives not configured yet ({self.boot_error or self.phase})")
            self.beat.tick()
            self.write_status()
            self.write_text_status()
            time.sleep(0.02)
        return True

    def _boot_once(self, reconnect: bool) -> None:
        if reconnect:
            self.master.reconnect()
        self.master.configure()
        self.boot_error = ""
        if self.master.cfg.homing.method == "absolute":
            self.home_now()

    def boot(self, retry: float, reconnect: bool = False) -> bool:
        """Configure the drives (retrying until they answer; ``reconnect``: reopen the transport first, until that
        succeeds) and home absolute encoders; False when told to stop meanwhile."""
        self.phase = "booting"
        while True:
            self.boot_attempts += 1
            try:
                self._boot_once(reconnect)
                return True
            except (DriveError, OSError, can.CanError, TransportError) as e:
                self.boot_error = f"drive boot failed: {e}"
                log.warning("%s (retry in %.1f s)", self.boot_error, retry)
                if not self.idle(retry):
                    return False

    def home_now(self) -> None:
        self.phase = "homing"
        try:
            self.master.home()
            msg, ok = "homed", True
        except (DriveError, RuntimeError) as e:
            msg, ok = f"homing failed: {e}", False
            self.boot_error = msg
        if self.home_request is not None:
            self._finish(self.home_request, ok, msg)
            self.home_request = None

    def reboot_now(self, retry: float) -> bool:
        """Recover after a transport failure: reopen the CAN transport and boot the drives again. The recover
        command is answered after the first attempt; while the bus stays down the core keeps retrying."""
        cid, self.reboot_request = self.reboot_request, None
        self.phase = "booting"
        log.warning("re-booting the CAN bus: %s", self.master.bus_error)
        self.ctl.recover()
        try:
            self._boot_once(reconnect=True)
        except (DriveError, OSError, can.CanError, TransportError) as e:
            self._finish(cid, False, f"re-boot failed, retrying every {retry:g} s: {e}")
            return self.boot(retry, reconnect=True)
        self._finish(cid, self.master.homed, "bus re-booted, drives configured and homed: arm again"
                     if self.master.homed else f"bus re-booted, homing failed: {self.boot_error}")
        return True

    def serve(self, retry: float = 1.0) -> int:
        """Run the cycle until shutdown (stopping only to home over SDO or to re-boot a failed bus)."""
        while True:
            self.phase = "running"
            self.stop_event.clear()
            stats = self.master.run(self.cycle, self.stop_event, self.post_sync)
            log.info("cycle stopped: %d cycles, %d missed deadlines", stats["cycles"], stats["missed"])
            if self.peer_lost or self.terminate:
                break
            if self.reboot_request is not None:
                if not self.reboot_now(retry):
                    break
            elif self.home_request is not None:
                self.home_now()
            else:
                break
        self.phase = "stopped"
        self.write_status()
        self.write_text_status()
        return self.exit_code


def warm_up(robot, ctl: Controller) -> None:
    """Run every physics call of the cycle once before arming (compiles the kernels; the first cycle then costs
    what the thousandth does)."""
    warmup(robot)
    pose = np.asarray(robot.home_pose, dtype=float)
    z = np.zeros(6)
    lam = robot.ik(pose)
    robot.ik_velocity(pose, z)
    robot.ik_acceleration(pose, z, z)
    robot.fk_solve(lam, guess=pose, tol=1e-10, max_iter=8)
    robot.twist_from_sliders(pose, z)
    robot.accel_from_sliders(pose, z, z)
    robot.check(pose)
    for mode in FEEDFORWARD_MODES[1:]:
        robot.inverse_dynamics(pose, z, z, model=mode)
    # the setpoint sampling (a matrix product: OpenBLAS allocates its buffers at the first one of the process, and
    # after mlockall each page is faulted in there - 15-150 ms measured, which the drives saw as a lost SYNC)
    hermite5.evaluate(np.zeros((6, 6)), 0.5, ctl.dt)


def _lock_and_pin(cpus: list[int], lock_memory: bool) -> None:
    if cpus:
        try:
            os.sched_setaffinity(0, cpus)
            log.info("core pinned to CPU %s", cpus)
        except OSError as e:
            log.warning("CPU affinity %s not applied: %s", cpus, e)
    if lock_memory:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
            log.warning("mlockall failed (errno %d): pages may fault in the cycle", ctypes.get_errno())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hexaglide_core", description=__doc__.split("\n\n")[0])
    ap.add_argument("--shm", required=True, help="shared region created by the controller node")
    ap.add_argument("--controller-params", default="{}", help="JSON of the controller's (flattened) parameters")
    ap.add_argument("--drive-config", default="drives.yaml")
    ap.add_argument("--drive-overrides", default="{}", help="JSON/YAML mapping merged over the drive config")
    ap.add_argument("--park-timeout", type=float, default=15.0)
    ap.add_argument("--adapter-timeout", type=float, default=1.0, help="[s] adapter silent this long -> park, stop")
    ap.add_argument("--boot-retry", type=float, default=1.0)
    args = ap.parse_args(argv)
    region = attach_child(args.shm, ch.core_layout())
    logging.getLogger("canopen").setLevel(logging.WARNING)
    try:
        cfg = ControllerConfig.from_dict(unflatten(json.loads(args.controller_params)), "controller parameters")
        dcfg = load_drive_config(args.drive_config, overrides=parse_overrides(args.drive_overrides) or None)
        robot = load_robot(cfg.robot_config, payload=cfg.include_payload)
        clock = SyncClock()
        ctl = Controller(robot, cfg, float(dcfg.cycle_period), clock=clock)
    except (ConfigError, ValueError, OSError) as e:
        log.error("configuration error: %s", e)
        ch.write_text(region["status_text"], ch.dumps({"boot_error": f"configuration error: {e}"}))
        return EXIT_CONFIG
    warm_up(robot, ctl)
    _lock_and_pin(list(dcfg.cpu_affinity), dcfg.lock_memory)
    master = DriveMaster(dcfg)
    core = Core(region, ctl, master, args.park_timeout, args.adapter_timeout, clock)
    signal.signal(signal.SIGTERM, lambda *_: core.request_terminate("SIGTERM"))
    signal.signal(signal.SIGINT, signal.SIG_IGN)      # the adapter decides; Ctrl-C reaches the whole group
    code = EXIT_OK
    try:
        if core.boot(args.boot_retry):
            code = core.serve(args.boot_retry)
        else:
            code = core.exit_code
    except Exception as e:  # noqa: BLE001 - say why the core stopped, then stop
        log.exception("core failed")
        core.phase = "failed"
        core.boot_error = f"core failed: {type(e).__name__}: {e}"
        core.write_status()
        core.write_text_status()
        code = EXIT_FAILED
    finally:
        master.shutdown()
        core.beat.tick()
    return code


if __name__ == "__main__":
    threading.current_thread().name = "hexaglide-core"
    sys.exit(main())
