"""The HIL motion controller: one ``cycle(feedback) -> command`` per SYNC period (docs/ARCHITECTURE.md).

Pure numpy + ruckig, no ROS. It runs in the real-time core process (:mod:`hexaglide_hil.control.core`), where
:meth:`Controller.accept` takes setpoints that the ROS adapter validated and prepared
(:class:`hexaglide_hil.control.setpoints.SetpointValidator`) and :attr:`Controller.record` is each cycle's record
for the adapter. Nothing in :meth:`Controller.cycle` waits on DDS or on a lock.

One cycle, in order:

1. read the slider feedback (CycleFeedback of hexaglide_drivers.master); a drive fault or a drive that left
   Operation Enabled ends the motion (the master halts all six in the same cycle);
2. take the latest *valid* setpoint and sample it at ``now + command_lead`` (``now`` on the cycle grid, the
   wake-up jitter filtered out: :meth:`Controller._sample_time`; the known loop delay: the command
   written now is applied by the drives one SYNC later). Points are interpolated, beyond the last point the
   setpoint is extrapolated (Taylor, at most ``supervisor.max_extrapolation``);
3. inverse kinematics position/velocity/acceleration of the setpoint (eq. 2.8, 2.18, 2.19). The IK of every
   point is evaluated, vectorized, when the message is validated; the cycle interpolates it;
4. safety supervisor (:mod:`hexaglide_hil.control.supervisor`): target limits, setpoint stall -> jerk-limited stop and
   hold, braking distance to the stroke ends, workspace of the commanded pose, command limits;
5. ruckig step (:mod:`hexaglide_hil.control.slider_trajectory`), 6 DoF, per-slider v/a/j limits;
6. forward kinematics of the commanded sliders (warm start from the last commanded pose), platform twist and
   acceleration (robot.twist_from_sliders / accel_from_sliders);
7. inverse dynamics (``none`` | ``merlet`` | ``full``, thesis Ch. 3) with the configured payload -> slider force
   feedforward [N]; the commanded slider velocity is the velocity feedforward;
8. CycleCommand (position, velocity, force) for the RPDOs.

Fast path: while the generator reproduces the setpoint exactly (tracking inside the limits), the commanded sliders
*are* the setpoint's IK, so steps 6-7 are the setpoint's own pose/twist/accel and its inverse dynamics, which are
computed per message point with the IK and interpolated (identical to evaluating them per cycle, to the
interpolation error of the point spacing). Whenever the command leaves the setpoint (soft start, stop, clamped
limits, parking) the cycle evaluates FK, twist, acceleration and inverse dynamics itself.

States: ``disarmed`` -> (arm, homed, enabled) ``waiting`` -> (first valid setpoint) ``soft_start`` ->
``tracking``; stall/invalid target -> ``stopping`` -> ``holding`` -> (fresh setpoint) ``soft_start``;
``parking`` -> ``parked``; ``estop`` and ``fault`` follow the measured sliders until recovered and re-armed.
"""
from __future__ import annotations

import collections
import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from hexaglide_kinematics import hermite5
from hexaglide_kinematics import rotations as rot

from hexaglide_drivers.cycle import CycleCommand, CycleFeedback
from hexaglide_kinematics.configio import ConfigError

from .controller_config import ControllerConfig
from .setpoints import FEEDFORWARD_MODES, SetpointValidator, feedforward_forces
from .slider_trajectory import SliderTrajectory
from .supervisor import Setpoint, Supervisor, Verdict

N = 6

DISARMED, WAITING, SOFT_START, TRACKING, STOPPING, HOLDING, PARKING, PARKED, ESTOP, FAULT = (
    "disarmed", "waiting", "soft_start", "tracking", "stopping", "holding", "parking", "parked", "estop", "fault")
MOVING_STATES = (SOFT_START, TRACKING, STOPPING, PARKING)
STATES = (DISARMED, WAITING, SOFT_START, TRACKING, STOPPING, HOLDING, PARKING, PARKED, ESTOP, FAULT)
STATE_CODE = {name: i for i, name in enumerate(STATES)}
SAMPLE_PULL = 0.05          # per cycle: how fast the setpoint's sample time follows the clock (Controller._sample_time)


# ----------------------------------------------------------------------------------------------- records
@dataclass
class CycleRecord:
    """What one cycle did, for the publishers (built without copies of large data)."""

    t: float
    cycle: int
    state: str
    lam_meas: np.ndarray
    lamd_meas: np.ndarray
    force_meas: np.ndarray
    lam_cmd: np.ndarray
    lamd_cmd: np.ndarray
    lamdd_cmd: np.ndarray
    force_ff: np.ndarray
    pose_cmd: np.ndarray
    twist_cmd: np.ndarray
    accel_cmd: np.ndarray
    pose_ref_meas: np.ndarray | None    # commanded pose the measurement should match (delay-aligned)
    compute_s: float
    reason: str
    setpoint_published: float = math.nan  # DDS source timestamp of the setpoint in use (wall clock) [s]
    setpoint_received: float = math.nan   # ... and when the adapter received it [s]


# ----------------------------------------------------------------------------------------------- controller
class Controller:
    """Cycle function of the HIL controller; see the module docstring for the order of operations."""

    def __init__(self, robot: Any, cfg: ControllerConfig, dt: float = 0.004,
                 clock: Callable[[], float] = time.time):
        if cfg.feedforward not in FEEDFORWARD_MODES:
            raise ConfigError(f"feedforward: expected one of {FEEDFORWARD_MODES}, got {cfg.feedforward!r}")
        self.robot = robot
        self.cfg = cfg
        self.dt = float(dt)
        self.clock = clock
        self.limits = cfg.slider_limits(robot)
        self.soft_limits = self.limits.scaled(cfg.soft_start_scale, velocity_factor=cfg.soft_start_velocity_scale)
        self.park_limits = self.limits.scaled(cfg.park_scale)
        self.supervisor = Supervisor(robot, self.limits, cfg.supervisor, self.dt)
        self.gen = SliderTrajectory(self.limits, self.dt, cfg.synchronization)
        self.offset = SliderTrajectory(self.soft_limits, self.dt, cfg.synchronization)
        self.feedforward = cfg.feedforward
        park = np.asarray(cfg.park_pose if cfg.park_pose else robot.home_pose, dtype=float)
        rep = robot.check(park)
        if not bool(rep.ok):
            raise ConfigError(f"controller.yaml: controller.ros__parameters.park_pose: expected a pose inside the "
                              f"workspace, got {park.tolist()}: {rep.summary(3)}")
        self.park_pose = park
        self.park_lam = np.asarray(robot.ik(park), dtype=float)

        self.state = DISARMED
        self.reason = "not armed"
        self.homed = False
        self.enabled = False
        self._latest: Setpoint | None = None        # swapped by accept(), read once per cycle
        self.validator = SetpointValidator(robot, self.supervisor, cfg, clock)
        self._initialised = False
        self._pose_cmd = np.asarray(robot.home_pose, dtype=float).copy()
        self._twist_cmd = np.zeros(N)
        self._accel_cmd = np.zeros(N)
        self._force = np.zeros(N)
        self._prev_lamdd: np.ndarray | None = None
        self._hold_since = 0.0
        self._requests: collections.deque = collections.deque()
        self._disarm_after_stop = False
        self._cycle = 0
        self._t_sample: float | None = None    # the setpoint's sample time on the cycle grid (see _sample_time)
        self._slow = 0
        self._belt_k = float(cfg.belt_stiffness)
        self._prev_tau: np.ndarray | None = None
        lag = int(round((cfg.command_lead + cfg.feedback_delay) / self.dt))
        self._pose_hist: collections.deque = collections.deque(maxlen=max(lag, 0) + 1)
        self.record: CycleRecord | None = None     # what the last cycle did
        self.events: collections.deque = collections.deque(maxlen=256)   # (t, text) state changes, rejections
        self.violations = 0          # command backstop hits (must stay 0)
        self.last_feedback: CycleFeedback | None = None
        self._static_lam: np.ndarray | None = None  # the standstill whose FK + dynamics are cached
        self._static_tau = np.zeros(N)

    # -------------------------------------------------------------------- setpoints
    def accept(self, sp: Setpoint, feedforward: str | None = None) -> bool:
        """Make a validated, prepared setpoint the latest target (a reference swap, read once per cycle).

        A setpoint prepared for another feedforward mode than the current one is refused (its forces belong to
        the old mode): the adapter prepares the next one with the new mode.
        """
        if feedforward is not None and feedforward != self.feedforward:
            return False
        self._latest = sp
        return True

    def submit(self, sp: Setpoint) -> Verdict:
        """Validate, prepare and accept a setpoint in this process (library use and tests; the HIL session
        validates in the adapter process and hands the result to :meth:`accept` through shared memory)."""
        v = self.validator.validate(sp)
        if not v.ok:
            if v.reason.startswith(("ignored", "skipped")):
                return Verdict(True, v.reason)
            self.events.append((self.clock(), f"setpoint rejected: {v.reason}"))
            return v
        self.accept(v.setpoint)
        return v

    def set_feedforward(self, mode: str) -> None:
        if mode not in FEEDFORWARD_MODES:
            raise ValueError(f"feedforward: expected one of {FEEDFORWARD_MODES}, got {mode!r}")
        self.feedforward = mode
        self.validator.set_feedforward(mode)
        self._latest = None          # the fast path's precomputed forces belong to the old mode
        self.events.append((self.clock(), f"feedforward -> {mode}"))

    def arm(self, fb: CycleFeedback | None = None) -> tuple[bool, str]:
        """Allow motion (from the next cycle) if the drives are homed and enabled (``fb``: the latest feedback,
        default the one of the last cycle)."""
        fb = fb if fb is not None else self.last_feedback
        if fb is None:
            return False, "no drive feedback yet"
        if not fb.homed:
            return False, "not homed: call home first"
        if not fb.all_enabled:
            return False, "drives not in Operation Enabled"
        if self.state in (ESTOP, FAULT):
            return False, f"in {self.state}: recover first"
        self._requests.append("arm")
        return True, "arming"

    def disarm(self) -> tuple[bool, str]:
        self._requests.append("disarm")
        return True, "stopping and disarming"

    def estop(self) -> None:
        self._requests.append("estop")

    def recover(self) -> None:
        self._requests.append("recover")

    def park(self) -> None:
        self._requests.append("park")

    # -------------------------------------------------------------------- helpers
    def _dynamics(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> np.ndarray:
        return feedforward_forces(self.robot, self.feedforward, pose, twist, accel)

    def _set_state(self, state: str, reason: str, now: float) -> None:
        if state != self.state:
            self.events.append((now, f"{self.state} -> {state}: {reason}"))
        self.state = state
        self.reason = reason

    def _sample_time(self, now: float) -> float:
        """The time the setpoint is sampled at (before the command lead): exactly one period after the last one
        while the clock stays within half a period of it, pulled towards the clock by ``SAMPLE_PULL`` of the error per
        cycle beyond that (a skipped deadline), re-synced to the clock after a gap of more than two periods.

        The generator steps exactly ``dt`` per cycle. Sampled at the wall clock of the cycle's wake-up, the target
        moved by ``v (dt + jitter)``: a wake-up late by 1-7 ms (measured in the closed loop, with and without a
        missed deadline) made ruckig catch up within one cycle, -5.5 / +5.5 rad/s^2 in pitch and a 25 Hz ringing of
        the plant that the balance measured and the 50 Hz command stream did not (docs/sea_model.md
        "Continuity"); even a 20 us noise of the sample time makes ruckig leave the exact reproduction at some phases
        of the motion (up to 14 m/s^2 of slider acceleration, test_ctrl_sample_time.py). On the grid the jitter
        leaves the target alone; a skipped deadline is caught up over ~20 cycles."""
        t = self._t_sample
        step = self.dt
        err = now - (t + step) if t is not None else math.inf
        if abs(err) > 2.0 * step:           # start, a gap: on the clock
            t = now
        elif abs(err) > 0.5 * step:         # a skipped deadline / drift: pulled, smoothly
            t = t + step + SAMPLE_PULL * err
        else:                               # wake-up jitter: exactly one period on (the generator steps dt)
            t = t + step
        self._t_sample = t
        return t

    def _sample(self, sp: Setpoint, t: float):
        """Setpoint at time t: (lam, lamd, lamdd, tau, pose, twist, accel) or None when stale.

        Between points the slider IK follows a quintic Hermite polynomial (positions, velocities and
        accelerations of both points matched, so the generator can reproduce it exactly); the platform pose,
        twist, acceleration and the feedforward are interpolated linearly. Beyond the points: Taylor
        extrapolation, at most ``supervisor.max_extrapolation``.
        """
        ts = sp.t
        h_max = self.cfg.supervisor.max_extrapolation
        if ts.shape[0] > 1 and ts[0] <= t <= ts[-1]:
            k = min(int(np.searchsorted(ts, t, side="right")) - 1, ts.shape[0] - 2)
            h = float(ts[k + 1] - ts[k])
            s = (t - float(ts[k])) / h
            lam, lamd, lamdd = hermite5.evaluate(sp.coef[k], s, h)
            lin = sp.lin[k] * (1.0 - s) + sp.lin[k + 1] * s   # tau, pose, twist, accel
            return lam, lamd, lamdd, lin[0:6], lin[6:12], lin[12:18], lin[18:24]
        k = 0 if t < ts[0] else ts.shape[0] - 1
        h = t - ts[k]
        if abs(h) > h_max:
            return None
        lam = sp.lam[k] + sp.lamd[k] * h + 0.5 * sp.lamdd[k] * h * h
        lamd = sp.lamd[k] + sp.lamdd[k] * h
        pose = sp.poses[k].copy()
        pose[:3] += sp.twists[k][:3] * h + 0.5 * sp.accels[k][:3] * h * h
        pose[3:] += rot.rpy_rates_from_omega(pose[3:], sp.twists[k][3:]) * h
        twist = sp.twists[k] + sp.accels[k] * h
        tau = sp.tau[k]
        if ts.shape[0] > 1 and k > 0:   # linear extrapolation of the feedforward from the last two points
            tau = tau + (sp.tau[k] - sp.tau[k - 1]) * (h / (ts[k] - ts[k - 1]))
        return lam, lamd, sp.lamdd[k], tau, pose, twist, sp.accels[k]

    def _hold_command(self, lam: np.ndarray) -> CycleCommand:
        return CycleCommand(position=np.asarray(lam, dtype=float).copy(), velocity=np.zeros(N), force=np.zeros(N))

    def _follow_measured(self, fb: CycleFeedback) -> None:
        """Keep the generator on the measured sliders (drives not under our control)."""
        pos = np.asarray(fb.position, dtype=float)
        if self._belt_k > 0.0:          # the carriage, not the motor side, is the generator's state
            pos = pos - fb.force / self._belt_k
        if np.all(np.isfinite(pos)):
            self.gen.reset(pos)
            self._initialised = True

    def _handle_requests(self, fb: CycleFeedback, now: float) -> None:
        while self._requests:
            req = self._requests.popleft()
            if req == "estop":
                self._set_state(ESTOP, "e-stop", now)
            elif req == "recover":
                if self.state in (ESTOP, FAULT):
                    self._set_state(DISARMED, "recovered: arm again", now)
            elif req == "arm":
                if self.state in (DISARMED, PARKED) and fb.homed and fb.all_enabled:
                    self._follow_measured(fb)
                    self._prev_lamdd = None
                    self._set_state(WAITING, "armed: waiting for a valid setpoint", now)
            elif req == "disarm":
                if self.state in MOVING_STATES or self.state in (WAITING, HOLDING):
                    self._set_state(STOPPING, "disarm requested", now)
                    self._disarm_after_stop = True
            elif req == "park":
                if self.state in (WAITING, SOFT_START, TRACKING, STOPPING, HOLDING, PARKED):
                    self._set_state(PARKING, "park requested", now)

    # -------------------------------------------------------------------- the cycle
    def cycle(self, fb: CycleFeedback) -> CycleCommand:
        """One control cycle (see module docstring). Never raises for bad data; never blocks."""
        t_start = time.perf_counter()
        now = self.clock()
        self._cycle += 1
        self.last_feedback = fb
        self.homed = bool(fb.homed)
        self.enabled = bool(fb.all_enabled)
        self._handle_requests(fb, now)

        # 1. drive health: a fault or a drive leaving Operation Enabled ends the motion
        faults = fb.faults
        if self.state not in (DISARMED, ESTOP, FAULT) and (faults or not self.enabled):
            self._set_state(FAULT, "drive fault: " + ("; ".join(faults) if faults else "drive not enabled"), now)
        if self.state in (DISARMED, ESTOP, FAULT) and not self.enabled:
            self._follow_measured(fb)
        if not self._initialised:
            self._follow_measured(fb)
            if not self._initialised:
                return self._finish(fb, t_start, now, None, np.zeros(N))

        sp = self._latest
        target = None
        if sp is not None:
            target = self._sample(sp, self._sample_time(now) + self.cfg.command_lead)
        fresh = sp is not None and target is not None and now - sp.received <= self.cfg.supervisor.stall_timeout
        st = self.state

        # 2. state transitions on the setpoint
        if st == WAITING and fresh:
            self._start_catch_up(target, now, "soft start from the measured pose")
        elif st == HOLDING and fresh and sp.received > self._hold_since and not self._disarm_after_stop:
            self._start_catch_up(target, now, "setpoint stream resumed")
        elif st in (SOFT_START, TRACKING) and not fresh:
            self._stop(now, "setpoint stall: no valid setpoint for "
                            f"{(now - sp.received) if sp is not None else float('inf'):.3f} s")
        if self.state in (SOFT_START, TRACKING):
            ok, why, lam_t = self.supervisor.check_target(target[0], target[1], target[2])
            if not ok:
                self._stop(now, why)
            else:
                target = (lam_t,) + tuple(target[1:])

        # 3. generator step
        st = self.state
        fast = False
        if st == TRACKING:
            res = self.gen.step(target[0], target[1], target[2])
            s = res.state
            fast = (not res.fallback and float(np.abs(s.position - target[0]).max()) < 1e-9
                    and float(np.abs(s.velocity - target[1]).max()) < 1e-7)
        elif st == SOFT_START:
            off = self.offset.step(np.zeros(N), np.zeros(N), np.zeros(N))
            o = off.state
            res = self.gen.step(target[0] + o.position, target[1] + o.velocity, target[2] + o.acceleration)
            if off.finished or off.fallback:
                self._set_state(TRACKING, "tracking", now)
        elif st == STOPPING:
            res = self.gen.stop_step()
            if res.finished:
                self._hold_since = now
                if self._disarm_after_stop:
                    self._disarm_after_stop = False
                    self._set_state(DISARMED, "disarmed", now)
                else:
                    self._set_state(HOLDING, "holding: " + self.reason, now)
        elif st == PARKING:
            res = self.gen.step(self.park_lam, np.zeros(N), np.zeros(N), self.park_limits)
            if res.finished:
                self._set_state(PARKED, "parked", now)
                self._hold_since = now
        else:  # waiting, holding, parked, disarmed (enabled), estop/fault (following measured)
            res = None
            self.gen.hold()
        s = self.gen.state
        if res is not None and res.fallback:
            self.events.append((now, f"trajectory fallback stop: {res.error}"))
            if self.state not in (STOPPING,):
                self._stop(now, f"trajectory generator failed ({res.error}): safe stop")

        # 4. braking distance to the stroke ends (independent of ruckig)
        if self.state in (SOFT_START, TRACKING, PARKING):
            brake, why = self.supervisor.must_brake(s.position, s.velocity, s.acceleration)
            if brake:
                self._stop(now, why)

        # 5. platform state of the command and feedforward
        if fast:
            pose_c, twist_c, accel_c, tau = target[4], target[5], target[6], target[3]
        else:
            pose_c, twist_c, accel_c, tau = self._platform_and_dynamics(s, now)
        if self.state in (SOFT_START, TRACKING, PARKING) and not fast:
            ok, why = self.supervisor.check_workspace(pose_c)
            if not ok:
                self._stop(now, why)
        return self._finish(fb, t_start, now, (s, pose_c, twist_c, accel_c), tau)

    def _start_catch_up(self, target, now: float, why: str) -> None:
        """Soft start / resume: a jerk-limited offset from the generator state to the moving setpoint decays to 0."""
        s = self.gen.state
        self.offset.reset(s.position - target[0], s.velocity - target[1], s.acceleration - target[2])
        self._set_state(SOFT_START, why, now)

    def _stop(self, now: float, why: str) -> None:
        if self.state in (SOFT_START, TRACKING, PARKING, WAITING, HOLDING):
            self._set_state(STOPPING, why, now)

    def _platform_and_dynamics(self, s, now: float):
        """FK of the commanded sliders (warm start), twist, acceleration and inverse dynamics."""
        moving = bool(np.any(s.velocity != 0.0) or np.any(s.acceleration != 0.0))
        if not moving and not np.any(self._twist_cmd) and not np.any(self._accel_cmd) \
                and self._static_lam is not None and np.array_equal(self._static_lam, s.position):
            return self._pose_cmd, self._twist_cmd, self._accel_cmd, self._static_tau
        self._slow += 1
        if moving and self._slow % self.cfg.transition_dynamics_every:
            return self._pose_cmd, self._twist_cmd, self._accel_cmd, self._force
        try:
            res = self.robot.fk_solve(s.position, guess=self._pose_cmd, tol=1e-10, max_iter=8)
            ok = bool(res.converged)
        except Exception:  # noqa: BLE001 - any FK failure is a safe stop, never an exception in the cycle
            ok = False
        if not ok:
            if self.state in (SOFT_START, TRACKING, PARKING):
                self._stop(now, "forward kinematics of the command did not converge")
            return self._pose_cmd, np.zeros(N), np.zeros(N), self._force
        pose = res.pose
        with np.errstate(all="ignore"):
            twist = self.robot.twist_from_sliders(pose, s.velocity) if moving else np.zeros(N)
            accel = self.robot.accel_from_sliders(pose, twist, s.acceleration) if moving else np.zeros(N)
        tau = self._dynamics(pose, twist, accel)
        if not np.all(np.isfinite(tau)):
            tau = np.zeros(N)
        self._pose_cmd, self._twist_cmd, self._accel_cmd = pose, twist, accel
        if not moving:
            self._static_lam, self._static_tau = s.position.copy(), tau
        return pose, twist, accel, tau

    def _finish(self, fb: CycleFeedback, t_start: float, now: float, out, tau: np.ndarray) -> CycleCommand:
        s = self.gen.state
        under_control = self.enabled and self.state not in (ESTOP, FAULT)
        if out is not None:
            _, pose_c, twist_c, accel_c = out
            self._pose_cmd, self._twist_cmd, self._accel_cmd = pose_c, twist_c, accel_c
        # backstop: never send a command outside the limits (not under control, the command holds the measured
        # position and the generator only follows it)
        ok, why = (self.supervisor.command_within_limits(s.position, s.velocity, s.acceleration, self._prev_lamdd)
                   if under_control else (True, ""))
        if not ok:
            self.violations += 1
            self.events.append((now, f"command backstop: {why}"))
            lam = np.minimum(np.maximum(self.gen.state.position, self.supervisor.hard_lo), self.supervisor.hard_hi)
            self.gen.reset(lam if np.all(np.isfinite(lam)) else np.asarray(fb.position, dtype=float))
            s = self.gen.state
            self._stop(now, f"command backstop: {why}")
        if under_control:
            # "none" is a pure position command (the honest baseline); merlet/full add the commanded slider
            # velocity (velocity offset) and the inverse-dynamics force (torque offset)
            # The drive interpolates the position target linearly over the next SYNC period and holds the
            # offsets constant over it: the velocity and force offsets are taken at the middle of that period.
            force = np.asarray(tau, dtype=float)
            if self.cfg.feedforward_midpoint:
                vel = s.velocity - s.acceleration * (0.5 * self.dt)
                if self._prev_tau is not None:
                    force = 0.5 * (force + self._prev_tau)
            else:
                vel = s.velocity.copy()
            self._prev_tau = np.asarray(tau, dtype=float)
            if not (self.cfg.velocity_feedforward and self.feedforward != "none"):
                vel = np.zeros(N)
            pos = s.position.copy()
            if self._belt_k > 0.0 and self.feedforward != "none":
                # belt compliance: the drive controls the motor side; it must lead the carriage by the belt
                # stretch F / k under the feedforward force F so that the carriage follows the reference
                pos = pos + force / self._belt_k
            cmd = CycleCommand(position=pos, velocity=vel, force=force)
        else:
            cmd = self._hold_command(fb.position)
            force = np.zeros(N)
        self._prev_lamdd = s.acceleration.copy() if under_control else None
        self._force = force
        self._pose_hist.append(self._pose_cmd)
        ref = self._pose_hist[0] if len(self._pose_hist) == self._pose_hist.maxlen else None
        lam_m = fb.position
        if self._belt_k > 0.0:
            lam_m = lam_m - fb.force / self._belt_k      # carriage = motor side - belt stretch (motor force / k)
        sp = self._latest
        self.record = CycleRecord(now, self._cycle, self.state, lam_m, fb.velocity, fb.force, cmd.position,
                                  s.velocity, s.acceleration, cmd.force, self._pose_cmd, self._twist_cmd,
                                  self._accel_cmd, ref, time.perf_counter() - t_start, self.reason,
                                  sp.published if sp is not None else math.nan,
                                  sp.received if sp is not None else math.nan)
        return cmd
