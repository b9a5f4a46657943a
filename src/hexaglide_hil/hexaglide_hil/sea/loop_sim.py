"""The HIL loop and its offline truth in numpy (no ROS, no rig): time-domain counterparts of the stability analysis.

* :class:`OfflineTruth` -- the floater (same config, same sea, same seed) with the rotor-thrust model
  (``hexaglide_drivers.aero_model.RotorThrustModel``) acting on it directly: the thrust at the floater's own motion,
  mapped to the rig TCP and Froude-scaled, no rig, no balance, no payload, no delay, no filter, no stabilization.
  This is what the HIL session should reproduce ("the HIL is the offline simulation with a real, imperfect rig
  inside").
* :class:`HilLoopSim` -- the sea model inside a stand-in rig with the loop's timing (docs/sea_model.md): published
  batches every ``1 / publish_rate``, a controller sampling them ``command_lead`` ahead on its SYNC grid after a
  transport delay, a rig following the command ``servo_lag`` late, a balance measuring thrust + payload inertia and
  weight ``balance_delay`` before its stamp at ``wrench_rate`` (plus seeded noise), the compensation with a
  (possibly wrong) payload and a command shift waiting for the 50 Hz command stream as the node does, the wrench
  entering the model ``wrench_transport`` after its stamp, the node's timing estimators once a second. Slider forces of the rig's
  motion (``robot.inverse_dynamics``, thrust included) are recorded for the force-clamp checks.

The statistics both records are compared with are in :mod:`.motion_stats`.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from hexaglide_kinematics import rotations as rot

from .inertial_compensation import RigidPayload, WrenchTimingEstimator
from .motion_stats import MotionStats, motion_stats
from .sea_model import SeaModel, SeaModelConfig
from .setpoint_shapes import floater_to_tcp, trajectory_at, twist_to_rpy_rates

__all__ = ["OfflineTruth", "OfflineResult", "HilLoopSim", "HilRecord", "RigTiming"]

# ----------------------------------------------------------------------------------------------- offline truth
@dataclass
class OfflineResult:
    """Time series of the offline simulation: model time [s], floater state x (full scale) and the rig TCP pose it
    maps to (model scale), thrust wrench (model scale)."""

    t: np.ndarray
    x_full: np.ndarray
    tcp: np.ndarray
    aero: np.ndarray
    mean_pose: np.ndarray

    def stats(self, skip: float = 60.0, **kw) -> MotionStats:
        return motion_stats(self.t, self.tcp, self.mean_pose, skip=skip, **kw)


class OfflineTruth:
    """The floater with the rotor-thrust model on its own motion (module doc), stepped at the sea model's rate.

    ``cfg`` is the sea model's configuration (sea, seed, floater, scale, mean pose); the HIL-only parts (aero filter,
    prediction, stabilization damping, supervisor, aero ramp-in) are switched off here; ``aero_ramp_time`` (model
    scale) ramps the wind in like the HIL's aero ramp-in so that both start alike."""

    def __init__(self, cfg: SeaModelConfig, aero=None, aero_ramp_time: float | None = None):
        from .loop_supervisor import SupervisorConfig
        ramp = cfg.aero_ramp_time if aero_ramp_time is None else aero_ramp_time
        self.cfg = replace(cfg, aero_filter_hz=0.0, delay_mode="off", stabilization_damping=np.zeros(6),
                           supervisor=replace(SupervisorConfig(), enabled=False), aero_ramp_time=ramp,
                           divergence_factor=1e6, aero_timeout=1e9)
        self.sea = SeaModel(self.cfg)
        if aero is None:
            from hexaglide_drivers.aero_model import RotorThrustModel
            aero = RotorThrustModel.from_params({})
        self.aero = aero

    def run(self, duration: float, record_every: int = 2) -> OfflineResult:
        sea = self.sea
        c = self.cfg
        n = int(round(duration / c.dt))
        ts, xs, tcps, ws = [], [], [], []
        aero_on = self.aero is not False and c.aero_enabled
        for k in range(n):
            st = sea.model.state
            if aero_on:
                pose, twist, _ = floater_to_tcp(st[0:6], st[6:12], np.zeros(6), c.scale, c.mean_pose)
                w = self.aero.wrench(pose, twist, sea.t)
                sea.set_aero(w, sea.t)
            sea.step()
            if k % record_every == 0:
                st = sea.model.state
                pose, _, _ = floater_to_tcp(st[0:6], st[6:12], np.zeros(6), c.scale, c.mean_pose)
                ts.append(sea.t)
                xs.append(st[0:6].copy())
                tcps.append(pose)
                ws.append(sea.aero_model.copy())
        return OfflineResult(np.array(ts), np.array(xs), np.array(tcps), np.array(ws), c.mean_pose.copy())


# ----------------------------------------------------------------------------------------------- HIL loop
def _quintic_sample(tq: float, tp: np.ndarray, ps: np.ndarray, tw: np.ndarray, ac: np.ndarray) -> np.ndarray:
    """Pose (6,) of a message at ``tq`` as the controller samples it: the quintic Hermite between the two points
    around ``tq`` (positions, velocities and accelerations matched; rotations in rpy with their rates and
    accelerations from omega and omega-dot), a constant-velocity extrapolation beyond the last point."""
    if len(tp) == 1 or tq >= tp[-1]:
        return ps[-1] + tw[-1] * (tq - tp[-1]) if len(tp) > 1 else ps[0].copy()
    i = max(0, min(int(np.searchsorted(tp, tq)) - 1, len(tp) - 2))
    seg = slice(i, i + 2)
    return trajectory_at(np.array([tq]), tp[seg], *twist_to_rpy_rates(ps[seg], tw[seg], ac[seg]))[0][0]


@dataclass
class RigTiming:
    """The stand-in rig's timing (model-scale seconds; docs/sea_model.md derives the defaults)."""

    publish_rate: float = 100.0        # sea model setpoint messages [Hz]
    sp_transport: float = 0.001        # setpoint DDS transport
    sync_period: float = 0.004         # controller cycle; the drive reaches a command one cycle later
    command_lead: float = 0.0035       # controller samples the setpoint this far ahead
    servo_residual: float = 0.0005     # servo lag beyond the cycle
    balance_delay: float = 0.002       # balance sample older than its stamp
    wrench_rate: float = 100.0         # balance samples [Hz]
    wrench_transport: float = 0.001    # balance stamp -> sea model
    command_rate: float = 50.0         # controller's /hexaglide/platform/command [Hz]
    command_transport: float = 0.001

    @property
    def servo_lag(self) -> float:
        return self.sync_period + self.servo_residual

    @classmethod
    def from_config(cls, profile: str = "rig", publish_rate: float = 100.0) -> "RigTiming":
        """The timing of a configuration from the config files (docs/sea_model.md, timing table).

        ``rig``: config/drives.yaml cycle.period (the rig's SYNC), controller.yaml command_lead, a real balance 2 ms
        behind its stamp, DDS 1 ms. ``session``: the simulated session, config/session.yaml drive_overrides merged
        over drives.yaml; the mock balance publishes the plant state of the last SYNC (on average half a SYNC old
        at its stamp); DDS 3 ms on the loaded 2-core machine (FIELD_NOTES-style measurement: 0.4 ms when quiet)."""
        from hexaglide_kinematics.configio import deep_merge, load_yaml
        ctl, _ = load_yaml("controller.yaml")
        drv, _ = load_yaml("drives.yaml")
        cp = (ctl.get("controller", {}) or {}).get("ros__parameters", {}) or {}
        lead = float(cp.get("command_lead", 0.0035))
        command_rate = float(cp.get("publish_rate", 50.0))
        if profile == "rig":
            sync = float((drv.get("cycle", {}) or {}).get("period", 0.004))
            return cls(publish_rate=publish_rate, sp_transport=0.001, sync_period=sync, command_lead=lead,
                       balance_delay=0.002, wrench_transport=0.001, command_rate=command_rate,
                       command_transport=0.001)
        if profile != "session":
            raise ValueError(f"profile: expected 'rig' or 'session', got {profile!r}")
        import yaml
        ses, _ = load_yaml("session.yaml")
        ov = (ses.get("session", {}) or {}).get("drive_overrides") or ""
        ov = yaml.safe_load(ov) if isinstance(ov, str) and ov.strip() else (ov or {})
        merged = deep_merge(drv, ov if isinstance(ov, dict) else {})
        sync = float((merged.get("cycle", {}) or {}).get("period", 0.004))
        return cls(publish_rate=publish_rate, sp_transport=0.003, sync_period=sync, command_lead=lead,
                   balance_delay=0.5 * sync, wrench_transport=0.003, command_rate=command_rate,
                   command_transport=0.003)

    def scaled(self, factor: float) -> "RigTiming":
        """Every delay x ``factor`` (rates unchanged)."""
        return replace(self, sp_transport=self.sp_transport * factor, sync_period=self.sync_period * factor,
                       servo_residual=self.servo_residual * factor, balance_delay=self.balance_delay * factor,
                       wrench_transport=self.wrench_transport * factor,
                       command_transport=self.command_transport * factor)


@dataclass
class HilRecord:
    """What the sim recorded: model time, floater state (full scale), rig pose (model scale), compensated aero
    input (model scale), peak slider force per balance sample [N], sea model mode and supervisor state."""

    t: np.ndarray
    x_full: np.ndarray
    rig_pose: np.ndarray
    aero: np.ndarray
    slider_force: np.ndarray
    mode: list[str]
    supervisor: list[str]
    comp_shift: float
    prediction: float
    mean_pose: np.ndarray
    events: list[tuple[float, str]] = field(default_factory=list)

    def stats(self, skip: float = 60.0, **kw) -> MotionStats:
        return motion_stats(self.t, self.rig_pose, self.mean_pose, skip=skip, **kw)


class HilLoopSim:
    """The sea model closed through a stand-in rig and balance (module doc).

    ``true_payload`` is what the balance carries (default: the robot config's), ``comp_payload`` what the
    compensation subtracts (default: the same; ``true_payload.scaled(1 + eps)`` for a compensation error eps).
    ``comp_shift``: the command shift of the compensation (None: measured by a WrenchTimingEstimator, as the node
    does); ``prediction``: the model prediction horizon (None: measured as the node does: wrench timing against the
    published stream + wrench delay + filter delay)."""

    def __init__(self, sea: SeaModel, robot, aero=None, rig: RigTiming | None = None,
                 true_payload: RigidPayload | None = None, comp_payload: RigidPayload | None = None,
                 comp_shift: float | None = None, prediction: float | None = None, forces: bool = True,
                 estimator_period: float = 1.0, balance_noise: tuple[float, float] = (0.0, 0.0), seed: int = 0,
                 reproduce_positions: bool = False):
        self.sea = sea
        self.robot = robot
        if aero is None:
            from hexaglide_drivers.aero_model import RotorThrustModel
            aero = RotorThrustModel.from_params({})
        self.aero = aero
        self.rig = rig or RigTiming()
        self.true_payload = true_payload or RigidPayload.from_robot(robot)
        self.comp_payload = comp_payload or self.true_payload
        self.comp_shift_fixed = comp_shift
        self.prediction_fixed = prediction
        self.forces = forces
        self.estimator_period = estimator_period
        self.comp_shift = self.rig.servo_lag + self.rig.balance_delay if comp_shift is None else comp_shift
        self.timing_cmd = WrenchTimingEstimator(self.comp_payload.balance_wrench)
        self.timing_pub = WrenchTimingEstimator(self.comp_payload.balance_wrench)
        if prediction is not None:
            sea.delay = prediction
        self.noise = np.array([balance_noise[0]] * 3 + [balance_noise[1]] * 3)   # balance noise std [N, N m]
        self.rng = np.random.default_rng(seed)
        # True: the controller as the real one (docs/controller.md): the sampled reference POSITIONS are reproduced
        # exactly on the SYNC grid, so the rig's velocity and acceleration are their differences (a step between two
        # messages is an acceleration impulse), the command stream carries them, and the balance samples the rig's
        # state of the last cycle (the mock's snapshot). False: the rig moves with the messages' own twist/accel,
        # linearly interpolated (the stability analysis' assumption R = 1).
        self.reproduce_positions = reproduce_positions

    def _measured_prediction(self, apply_delay: float) -> float | None:
        lag = self.timing_pub.lag
        if lag is None:
            return None
        return lag + apply_delay + self.sea.filter_delay

    def run(self, duration: float, record_every: int = 2) -> HilRecord:
        sea, rig = self.sea, self.rig
        c = sea.cfg
        h = c.dt
        n = int(round(duration / h))
        pub_every = max(1, int(round(1.0 / (rig.publish_rate * h))))
        batches: deque = deque(maxlen=64)              # (stamp, t_points (K,), poses, twists, accels)
        cmd_t: deque = deque(maxlen=1000)
        cmd_s: deque = deque(maxlen=1000)              # (pose, twist, accel) stacked (18,)
        t_sync = 0.0
        t_wrench = 0.0
        t_cmd_pub = 0.0
        cmd_pub: deque = deque(maxlen=200)             # commands as the sea model receives them: (t_arrival, t, s)
        wrench_queue: deque = deque()                  # (t_arrival, t_stamp, measured)
        rec_t, rec_x, rec_p, rec_a, rec_m, rec_s = [], [], [], [], [], []
        forces: list = []
        events: list = []
        last_mode, last_sup = sea.mode, ""
        next_est = self.estimator_period
        apply_delays: deque = deque(maxlen=101)

        repro = self.reproduce_positions
        cyc: deque = deque(maxlen=3)                   # (t_sync, sampled pose) of the last cycles (reproduce mode)

        def cmd_at(tq: float) -> np.ndarray | None:
            if not cmd_t:
                return None
            ts = np.fromiter(cmd_t, float, len(cmd_t))
            if tq <= ts[0]:
                return cmd_s[0]
            i = int(np.searchsorted(ts, tq))
            if i >= len(ts):
                return cmd_s[-1]
            if repro:                                  # the state of the last cycle (no interpolation)
                return cmd_s[i - 1]
            w = (tq - ts[i - 1]) / (ts[i] - ts[i - 1])
            return cmd_s[i - 1] * (1 - w) + cmd_s[i] * w

        for k in range(n):
            sea.step()
            t = sea.t
            if k % pub_every == 0:
                b = sea.setpoints(t)
                batches.append((b.t, b.t + b.t_offsets, b.poses.copy(), b.twists.copy(), b.accels.copy()))
                self.timing_pub.add_reference(b.t, b.poses[0], b.twists[0], b.accels[0])
            # controller cycles up to now: sample the latest arrived batch command_lead ahead
            while t_sync <= t:
                avail = [bb for bb in batches if bb[0] + rig.sp_transport <= t_sync]
                if avail:
                    stamp, tp, ps, tw, ac = avail[-1]
                    tq = t_sync + rig.command_lead
                    s = np.hstack([ps, tw, ac])
                    if repro:
                        sv = _quintic_sample(tq, tp, ps, tw, ac)
                        cyc.append((t_sync, sv))
                        if len(cyc) == 3:      # the middle cycle's velocity / acceleration from the positions
                            dt = rig.sync_period
                            p0, p1, p2 = cyc[0][1], cyc[1][1], cyc[2][1]
                            rd, rdd = (p2[3:6] - p0[3:6]) / (2 * dt), (p2[3:6] - 2 * p1[3:6] + p0[3:6]) / dt ** 2
                            tw1 = np.concatenate([(p2[0:3] - p0[0:3]) / (2 * dt), rot.omega_from_rpy_rates(p1[3:6], rd)])
                            ac1 = np.concatenate([(p2[0:3] - 2 * p1[0:3] + p0[0:3]) / dt ** 2,
                                                  rot.omega_dot_from_rpy(p1[3:6], rd, rdd)])
                            cmd_t.append(cyc[1][0])
                            cmd_s.append(np.concatenate([p1, tw1, ac1]))
                    else:
                        if len(tp) == 1:
                            sv = s[0]
                        elif tq >= tp[-1]:
                            sv = s[-1] + (s[-1] - s[-2]) * (tq - tp[-1]) / (tp[-1] - tp[-2])
                        else:
                            sv = np.array([np.interp(tq, tp, s[:, j]) for j in range(18)])
                        cmd_t.append(t_sync)
                        cmd_s.append(sv)
                t_sync += rig.sync_period
            # the controller publishes its command at command_rate
            while t_cmd_pub <= t:
                sv = cmd_at(t_cmd_pub)
                # (reproduce mode: the latest cycle's state is known one cycle late, its differences need the next)
                if sv is not None and cmd_t and cmd_t[-1] >= t_cmd_pub - (2.5 if repro else 1.0) * rig.sync_period:
                    cmd_pub.append((t_cmd_pub + rig.command_transport, t_cmd_pub, sv))
                t_cmd_pub += 1.0 / rig.command_rate
            # balance samples
            while t_wrench <= t:
                phys = cmd_at(t_wrench - rig.balance_delay - rig.servo_lag)
                if phys is not None:
                    pose, twist, acc = phys[0:6], phys[6:12], phys[12:18]
                    aero = self.aero.wrench(pose, twist, t_wrench - rig.balance_delay)
                    meas = self.true_payload.balance_wrench(pose, twist, acc) + aero
                    if np.any(self.noise):
                        meas = meas + self.rng.normal(0.0, 1.0, 6) * self.noise
                    wrench_queue.append((t_wrench + rig.wrench_transport, t_wrench, meas))
                    if self.forces:
                        tau = self.robot.inverse_dynamics(pose, twist, acc, wrench=aero)
                        forces.append((t_wrench, float(np.max(np.abs(tau)))))
                t_wrench += 1.0 / rig.wrench_rate
            # the sea model's compensation: waits for the command covering the sample (as the node)
            arrived = [cp for cp in cmd_pub if cp[0] <= t]
            latest_cmd = arrived[-1][1] if arrived else None
            while wrench_queue and wrench_queue[0][0] <= t:
                t_arr, t_w, meas = wrench_queue[0]
                t_need = t_w - self.comp_shift
                if latest_cmd is not None and latest_cmd < t_need and t - t_arr < 0.03:
                    break
                wrench_queue.popleft()
                self.timing_cmd.add_wrench(t_w, meas)
                self.timing_pub.add_wrench(t_w, meas)
                sv = None
                if arrived:
                    ta = np.array([cp[1] for cp in arrived])
                    i = int(np.searchsorted(ta, t_need))
                    if i <= 0:
                        sv = arrived[0][2]
                    elif i >= len(ta):
                        sv = arrived[-1][2]
                    else:
                        w = (t_need - ta[i - 1]) / (ta[i] - ta[i - 1])
                        sv = arrived[i - 1][2] * (1 - w) + arrived[i][2] * w
                if sv is None:
                    continue
                comp = meas - self.comp_payload.balance_wrench(sv[0:6], sv[6:12], sv[12:18])
                sea.set_aero(comp, t)
                apply_delays.append(t - t_w)
            for cp in list(cmd_pub)[-3:]:
                if cp[0] <= t and (not self.timing_cmd._ref_t or cp[1] > self.timing_cmd._ref_t[-1]):
                    self.timing_cmd.add_reference(cp[1], cp[2][0:6], cp[2][6:12], cp[2][12:18])
            # the node's estimators, once a second
            if t >= next_est:
                next_est += self.estimator_period
                if self.comp_shift_fixed is None:
                    lag = self.timing_cmd.update()
                    if lag is not None:
                        self.comp_shift = lag
                if self.prediction_fixed is None:
                    self.timing_pub.update()
                    zoh = 0.5 / rig.wrench_rate
                    d = self._measured_prediction((float(np.median(apply_delays)) if apply_delays else 0.0) + zoh)
                    if d is not None:
                        sea.delay_target = min(max(d + c.delay_offset, 0.0), c.delay_max)
            if sea.mode != last_mode:
                events.append((t, f"mode {sea.mode}: {sea.diverged_reason}"))
                last_mode = sea.mode
            st = sea.supervisor.state if sea.supervisor is not None else "off"
            if st != last_sup:
                events.append((t, f"supervisor {st}: {sea.supervisor.reason if sea.supervisor else ''}"))
                last_sup = st
            if k % record_every == 0:
                phys = cmd_at(t - rig.servo_lag)
                rec_t.append(t)
                rec_x.append(sea.model.state[0:6].copy())
                rec_p.append(phys[0:6].copy() if phys is not None else c.mean_pose.copy())
                rec_a.append(sea.aero_model.copy())
                rec_m.append(sea.mode)
                rec_s.append(st)
        return HilRecord(np.array(rec_t), np.array(rec_x), np.array(rec_p), np.array(rec_a),
                         np.array(forces) if forces else np.zeros((0, 2)), rec_m, rec_s, self.comp_shift, sea.delay,
                         c.mean_pose.copy(), events)
