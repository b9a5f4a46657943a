"""``sea_model``: the HIL floating-platform model as a node (thin adapter over :mod:`hexaglide_hil.sea.sea_model`).

In:  ``/hexaglide/balance/wrench`` (geometry_msgs/WrenchStamped, balance at the TCP, base frame),
     ``/hexaglide/platform/command`` (trajectory_msgs/MultiDOFJointTrajectory, 1 point: the controller's commanded
     pose/twist/accel; used for the inertial compensation), ``/hexaglide/platform/pose`` (geometry_msgs/PoseStamped,
     measured; used to measure the loop delay).
Out: ``/hexaglide/setpoint/trajectory`` (MultiDOFJointTrajectory: points at stamp + t_offsets, predicted by the
     compensated delay), ``/hexaglide/sea_model/aero_wrench`` (WrenchStamped, compensated aerodynamic wrench, model
     scale), ``/hexaglide/sea_model/floater_state`` (sensor_msgs/JointState: surge..yaw full scale [m, rad] with
     velocities and the full-scale aero wrench as effort, plus ``wave_elevation`` [m, full scale]),
     ``/diagnostics``.
Services: ``/hexaglide/sea_model/reset`` (std_srvs/Trigger: restart from rest after a safe stop),
     ``/hexaglide/sea_model/safe_stop`` (std_srvs/Trigger).

Parameters: config/sea_model.yaml (read as defaults through ``config_file``; every key can be overridden with
``--ros-args -p``). With the defaults the node runs its embedded demo: the OC4-DeepCwind semi-submersible in a
JONSWAP sea (Hs 4 m, Tp 10 s) at 1:75, with the measured wrench when a balance publishes one.
"""
from __future__ import annotations

import math
import sys
import time
from collections import deque
from typing import Any

from hexaglide_drivers.blas_threads import use_single_threaded_blas

use_single_threaded_blas()      # before numpy loads (hexaglide_drivers.blas_threads says why)

import numpy as np  # noqa: E402

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hexaglide_drivers.config import load_drive_config
from hexaglide_kinematics.configio import ConfigError
from hexaglide_kinematics.ros_node import run_node
from hexaglide_kinematics.wrench_frames import tcp_wrench_in_base

from .floater import DOF_NAMES
from .inertial_compensation import (InertialCompensator, RigidPayload, WrenchTimingEstimator, inertial_loop_gain,
                                    load_payload_overlay)
from .loop_supervisor import LoopStatus
from .sea_model_diagnostics import sea_model_status
from .sea_model import LagEstimator, SeaModel, SeaModelConfig, load_sea_params
from .wrench_intake import IntakeConfig, WrenchIntake
from ..setpoint_msgs import make_trajectory, ns_to_stamp, parse_trajectory, pose_stamped_to_pose, wrench_from_msg

SETPOINT_TOPIC = "/hexaglide/setpoint/trajectory"
AERO_TOPIC = "/hexaglide/sea_model/aero_wrench"
STATE_TOPIC = "/hexaglide/sea_model/floater_state"

# node-only parameters (not part of SeaModelConfig) and their defaults
_NODE_DEFAULTS: dict[str, Any] = {
    "publish_rate": 100.0, "frame_id": "hexaglide_base", "robot_config": "", "workspace_check": True,
    "workspace_check_every": 5, "diagnostics_period": 1.0, "process_nice": -5,
    "aero.max_force": 30.0, "aero.max_moment": 60.0, "aero.max_step_force": 5.0, "aero.max_step_moment": 8.0,
    "aero.wrench_topic": "/hexaglide/balance/wrench",
    "compensation.inertial": True, "compensation.command_topic": "/hexaglide/platform/command",
    "compensation.command_timeout": 0.2, "compensation.match_timeout": 0.03,
    "compensation.servo_lag": "auto",
    "compensation.tracking_tolerance": 0.003, "compensation.tracking_tolerance_rot": 0.005,
    "compensation.measured_pose_topic": "/hexaglide/platform/pose",
    "compensation.payload_overlay": "", "compensation.timing_window": 4.0, "compensation.timing_max": 0.1,
    "supervisor.force_limit": 0.0, "supervisor.force_check_every": 2, "supervisor.delay_margin_check": True,
}
# node-only supervisor keys (the rest of supervisor.* belongs to SeaModelConfig)
_NODE_SUPERVISOR = ("supervisor.force_limit", "supervisor.force_check_every", "supervisor.delay_margin_check")


def _file_defaults(name: str) -> dict[str, Any]:
    return load_sea_params(name)


class SeaModelNode(Node):
    """Real-time sea model: waves + measured aero wrench -> floater -> rig setpoints."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__("sea_model", **node_kwargs)
        self.declare_parameter("config_file", "sea_model.yaml")
        cfg_file = self.get_parameter("config_file").get_parameter_value().string_value
        defaults = dict(_NODE_DEFAULTS)
        defaults.update(_file_defaults(cfg_file) if cfg_file else {})
        values: dict[str, Any] = {}
        for key, val in defaults.items():
            if isinstance(val, list):
                val = [float(v) for v in val]
            if isinstance(val, str):
                # dynamic typing: `-p prediction.delay_mode:=off` arrives as YAML bool false, `servo_lag:=0.01`
                # as a double; SeaModelConfig / the checks below validate and name the key
                self.declare_parameter(key, val, ParameterDescriptor(dynamic_typing=True))
            else:
                self.declare_parameter(key, val)
            v = self.get_parameter(key).value
            if isinstance(val, str) and isinstance(v, bool):
                v = "off" if v is False else "on"
            values[key] = v
        self.values = values
        self.cfg = SeaModelConfig.from_mapping({k: v for k, v in values.items() if k not in _NODE_DEFAULTS
                                                and not k.startswith("compensation.")}, where=cfg_file)
        self.frame_id = str(values["frame_id"])
        from hexaglide_kinematics import load_robot
        self.robot = load_robot(values["robot_config"] or None)
        check = (lambda poses: self.robot.check(poses).ok) if values["workspace_check"] else None  # noqa: E731
        # drives.max_force (config/drives.yaml): the slider force clamp the supervisor keeps away from
        self.max_force = float(values["supervisor.force_limit"]) or float(np.min(load_drive_config().max_force))
        self.sea = SeaModel(self.cfg, workspace_check=check, check_every=int(values["workspace_check_every"]),
                            force_check=self._force_ratio, force_check_every=int(values["supervisor.force_check_every"]))
        # the payload the compensation subtracts: an identified overlay when given, else the robot config's
        overlay = str(values["compensation.payload_overlay"])
        robot_payload = RigidPayload.from_robot(self.robot)
        self.payload = load_payload_overlay(overlay, gravity=robot_payload.gravity) if overlay else robot_payload
        comp = InertialCompensator.from_payload(self.payload) if values["compensation.inertial"] else None
        self.intake = WrenchIntake(comp, IntakeConfig(
            command_timeout=float(values["compensation.command_timeout"]),
            match_timeout=float(values["compensation.match_timeout"]),
            tracking_tolerance=float(values["compensation.tracking_tolerance"]),
            tracking_tolerance_rot=float(values["compensation.tracking_tolerance_rot"]),
            aero_limit=tuple([float(values["aero.max_force"])] * 3 + [float(values["aero.max_moment"])] * 3),
            mean_pose=tuple(float(v) for v in self.cfg.mean_pose),
            max_step=tuple([float(values["aero.max_step_force"])] * 3 + [float(values["aero.max_step_moment"])] * 3)))
        self.comp = comp
        self.loop_gain = inertial_loop_gain(self.payload.mass_matrix(), self.sea.params.inertia_total, self.cfg.scale)
        self.loop_status = LoopStatus()
        self.loop_why = "no balance wrench yet"
        self._cmd_prev: tuple | None = None         # the previous command sample, filed to the timing estimator late
        self.lag = LagEstimator(max_lag=self.cfg.delay_max)
        # lag of the measured platform pose behind the controller's command (servo + measurement): the fallback of
        # the compensation shift until the balance itself tells (wrench timing)
        self.servo_lag_est = LagEstimator(max_lag=0.1, window=3.0)
        sl = str(values["compensation.servo_lag"])
        self.servo_lag_auto = sl == "auto"
        if not self.servo_lag_auto:
            try:
                self.intake.servo_lag = float(sl)
            except ValueError:
                raise ConfigError(f"{cfg_file}: compensation.servo_lag: expected 'auto' or a number of seconds, "
                                  f"got {sl!r}") from None
        # measured timing of the balance samples: against the controller's command stream (the compensation's
        # shift) and against this node's published stream (the rig's lag, for the prediction)
        tw, tmax = float(values["compensation.timing_window"]), float(values["compensation.timing_max"])
        self.timing_cmd = WrenchTimingEstimator(self.payload.balance_wrench, window=tw, max_lag=tmax)
        self.timing_pub = WrenchTimingEstimator(self.payload.balance_wrench, window=tw, max_lag=tmax)
        self._wrench_dt: deque = deque(maxlen=101)
        self._last_wrench_stamp: float | None = None
        self.loop_delay = float("nan")
        self.delay_margin = float("nan")        # frozen-estimate delay margin of the loop analysis (factor)
        self.nominal_loop_delay = float("nan")
        if values["supervisor.delay_margin_check"]:
            self._analyse_margin()
        self.wrench_age = float("nan")
        self.n_wrench = 0
        self.n_wrench_rejected = 0
        self.wrench_reject_reason = ""
        self._pose_for_wrench = np.asarray(self.robot.home_pose, dtype=float).copy()  # latest measured TCP pose
        self._ages: deque = deque(maxlen=101)
        self.last_aero = np.zeros(6)
        self.publish_period = 1.0 / float(values["publish_rate"])
        self._n_pub = 0
        self._state_every = max(1, int(round(float(values["publish_rate"]) / 20.0)))   # floater state at ~20 Hz
        self._last_mode = "running"
        self.last_clamp_reason = ""
        self.overruns = 0
        self.cb_max: dict[str, float] = {}     # longest run of each callback [s] (diagnostic callback_max_ms)
        self._last_pub_wall: float | None = None
        self.publish_gap_max = 0.0             # longest wall-clock gap between two setpoint messages [s]
        self.step_time_max = 0.0
        self.step_time_sum = 0.0
        self.step_count = 0

        best_effort = QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
        self.pub_sp = self.create_publisher(MultiDOFJointTrajectory, SETPOINT_TOPIC, 10)
        self.pub_aero = self.create_publisher(WrenchStamped, AERO_TOPIC, 10)
        self.pub_state = self.create_publisher(JointState, STATE_TOPIC, 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        # the wrench: only the newest samples matter. With a deep queue a node that falls behind (a loaded machine)
        # feeds every sample depth x 10 ms late: measured 195 ms with depth 20, beyond the analysed delay limit
        latest = QoSProfile(depth=2, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
        self.create_subscription(WrenchStamped, values["aero.wrench_topic"], self._timed("wrench", self.on_wrench),
                                 latest)
        self.create_subscription(MultiDOFJointTrajectory, values["compensation.command_topic"],
                                 self._timed("command", self.on_command), best_effort)
        self.create_subscription(PoseStamped, values["compensation.measured_pose_topic"],
                                 self._timed("pose", self.on_measured_pose), best_effort)
        self.create_service(Trigger, "/hexaglide/sea_model/reset", self.on_reset)
        self.create_service(Trigger, "/hexaglide/sea_model/safe_stop", self.on_safe_stop)
        self.t0_ns = self.get_clock().now().nanoseconds
        # one timer at the publish rate; each tick advances the fixed-step (rate >= 200 Hz) model to the wall clock
        self.create_timer(self.publish_period, self._timed("tick", self.on_tick))
        if values["diagnostics_period"] > 0:
            self.create_timer(float(values["diagnostics_period"]), self._timed("diagnostics", self.publish_diagnostics))
        self.create_timer(1.0, self._timed("estimators", self.update_delay))
        p = self.sea.params
        self.get_logger().info(
            f"sea_model ready: {p.name} 1:{self.cfg.scale:g}, {self.cfg.rate:g} Hz, waves {self.cfg.wave_kind}, "
            f"radiation states {self.sea.model.rad.n}, natural periods (model scale) "
            + ", ".join(f"{n} {t / math.sqrt(self.cfg.scale):.2f} s"
                        for n, t in zip(DOF_NAMES, p.natural_periods_coupled()[0]) if math.isfinite(t))
            + f"; inertial loop gain {self.loop_gain:.2f} (payload vs scaled floater inertia; aero low-pass "
            f"{self.cfg.filter_text()} Hz); payload {self.payload.describe()}; loop delay margin "
            f"{self.delay_margin:.2f}x of {1e3 * self.nominal_loop_delay:.1f} ms; "
            f"{values['aero.wrench_topic']} -> {SETPOINT_TOPIC}")

    def _timed(self, name: str, fn):
        """``fn`` as a callback that records its longest run (a callback of ~0.1 s stalls the controller)."""
        def run(*args):
            t0 = time.perf_counter()
            try:
                return fn(*args)
            finally:
                dt = time.perf_counter() - t0
                if dt > self.cb_max.get(name, 0.0):
                    self.cb_max[name] = dt
        return run

    def _force_ratio(self, pose: np.ndarray, twist: np.ndarray, accel: np.ndarray) -> float:
        """Peak slider force the rig needs for a published point (full model with the payload) / max_force."""
        tau = self.robot.inverse_dynamics(pose, twist, accel, model="full")
        return float(np.max(np.abs(tau))) / self.max_force

    def _analyse_margin(self) -> None:
        """Delay margin of this configuration from the linear loop analysis (docs/sea_model.md), once at start:
        the measured loop delay is checked against it at run time."""
        try:
            from .loop_analysis import LoopPlant, delay_margin
            from .loop_timing import default_timing
            plant = LoopPlant.build(self.cfg, floater=self.sea.params, robot=self.robot)
            timing = default_timing("rig", self.cfg, publish_rate=float(self.values["publish_rate"]))
            self.nominal_loop_delay = timing.loop_delay
            self.delay_margin = delay_margin(plant, timing, frozen=True)
        except Exception as e:  # the check is an aid; a failure must not stop the node
            self.get_logger().warn(f"loop analysis at start failed ({e}); no delay-margin check")

    # ------------------------------------------------------------------ time
    def model_time(self, ns: int | None = None) -> float:
        if ns is None:
            ns = self.get_clock().now().nanoseconds
        return (ns - self.t0_ns) * 1e-9

    # ------------------------------------------------------------------ inputs
    def on_wrench(self, msg: WrenchStamped) -> None:
        now_ns = self.get_clock().now().nanoseconds
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        try:       # the balance reports about the TCP in the platform frame, or about the base origin
            w = tcp_wrench_in_base(msg.header.frame_id, wrench_from_msg(msg), self._pose_for_wrench)
        except ValueError as exc:
            self.n_wrench_rejected += 1
            self.wrench_reject_reason = str(exc)
            return
        if not np.all(np.isfinite(w)):
            self.n_wrench_rejected += 1
            return
        age = (now_ns - stamp_ns) * 1e-9
        if stamp_ns == 0 or abs(age) > 1.0:   # unusable stamp: take the receive time
            stamp_ns, age = now_ns, 0.0
        self._ages.append(age)
        self.wrench_age = float(np.median(self._ages))      # robust to executor stalls
        t_w = self.model_time(stamp_ns)
        if self._last_wrench_stamp is not None and t_w > self._last_wrench_stamp:
            self._wrench_dt.append(t_w - self._last_wrench_stamp)
        self._last_wrench_stamp = t_w
        self.timing_cmd.add_wrench(t_w, w)
        self.timing_pub.add_wrench(t_w, w)
        self.intake.add_wrench(t_w, w, msg.header)
        self._process_pending(self.model_time(now_ns))

    def _process_pending(self, t_now: float) -> None:
        """The compensated samples (wrench_intake.WrenchIntake) into the model; the held input when the rig's state
        is not known; each applied sample republished on /hexaglide/sea_model/aero_wrench with its stamp."""
        for res in self.intake.process(t_now):
            if res[0] == "hold":
                if res[1] is not None:
                    self.sea.set_aero(res[1], t_now)
                continue
            _, t_w, aero, header = res
            if not self.sea.set_aero(aero, t_now):
                self.n_wrench_rejected += 1
                continue
            self.intake.accepted(t_w, aero, t_now)
            self.n_wrench += 1
            self.last_aero = aero
            out = WrenchStamped()
            out.header = header
            out.header.frame_id = self.frame_id
            f, m = out.wrench.force, out.wrench.torque
            f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in aero)
            self.pub_aero.publish(out)

    def on_command(self, msg: MultiDOFJointTrajectory) -> None:
        try:
            stamp_ns, frame, t_off, poses, twists, accels = parse_trajectory(msg, fill_missing=0.0)
        except ValueError:
            return
        if not (np.all(np.isfinite(poses[0])) and np.all(np.isfinite(twists[0])) and np.all(np.isfinite(accels[0]))):
            return
        t_c = self.model_time(stamp_ns) + float(t_off[0])
        self.intake.add_command(t_c, poses[0], twists[0], accels[0])
        self.servo_lag_est.add_setpoint(t_c, poses[0])
        prev, self._cmd_prev = self._cmd_prev, (t_c, poses[0], twists[0])
        if prev is not None:     # the timing reference with the interval-mean acceleration, one sample late
            acc = self.intake.cmd_accel.at(prev[0])
            if acc is not None:
                self.timing_cmd.add_reference(prev[0], prev[1], prev[2], acc)
        if self.intake.pending:
            self._process_pending(self.model_time())

    def on_measured_pose(self, msg: PoseStamped) -> None:
        try:
            pose = pose_stamped_to_pose(msg)
        except ValueError:
            return
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        t = self.model_time(stamp_ns)
        self.lag.add_measurement(t, pose)
        self.servo_lag_est.add_measurement(t, pose)
        self.intake.add_measured(t, pose)
        self._pose_for_wrench = pose

    def update_delay(self) -> None:
        """Once a second: the measured timing (docs/sea_model.md "Delay compensation").

        * compensation shift (``servo_lag: auto``): the balance timing against the controller's command stream
          (WrenchTimingEstimator), the pose-based servo lag until that is determined;
        * prediction (``delay_mode: auto``): rig lag behind the published stream (balance timing against it) +
          the wrench's measured delay to the model input (transport + wait for the command) + half the wrench
          interval (hold) + the aero filter's delay; the pose-based lag + wrench age until the balance tells.
        """
        pose_lag = self.servo_lag_est.update()
        w_lag = self.timing_cmd.update() if self.comp is not None else None
        if self.servo_lag_auto:
            if w_lag is not None:
                self.intake.servo_lag = w_lag
            elif pose_lag is not None:
                self.intake.servo_lag = pose_lag
        rig_lag = self.timing_pub.update()
        delays = self.intake.apply_delays
        apply = float(np.median(delays)) if delays else math.nan
        hold = 0.5 * float(np.median(self._wrench_dt)) if self._wrench_dt else 0.0
        lag = self.lag.update()
        if rig_lag is not None and math.isfinite(apply):
            target = rig_lag + apply + hold + self.sea.filter_delay
        elif lag is not None:
            age = 0.0 if math.isnan(self.wrench_age) else max(self.wrench_age, 0.0)
            target = lag + age + self.sea.filter_delay
        else:
            return
        # the loop delay the analysis means: setpoint age at the controller (half a publish period + transport,
        # not observable here) + balance timing behind the command + wrench to model input + hold
        if math.isfinite(apply):
            info = 0.5 * self.publish_period + 0.001
            self.loop_delay = info + self.intake.servo_lag + apply + hold
        if self.cfg.delay_mode == "auto":
            target = min(max(target + self.cfg.delay_offset, 0.0), self.cfg.delay_max)
            prev = self.sea.delay if self.sea.delay_target is None else self.sea.delay_target
            self.sea.delay_target = 0.7 * prev + 0.3 * target     # followed slew-limited (prediction.delay_slew)

    # ------------------------------------------------------------------ loop
    def on_tick(self) -> None:
        t = self.model_time()
        t_start = time.perf_counter()
        if self.intake.pending:
            self._process_pending(t)
        n = self.sea.advance_to(t, max_steps=50)
        if self.sea.t + self.cfg.dt < t:        # fell behind by more than 50 steps: skip ahead, count it
            self.overruns += 1
            self.sea.t = t
        self.publish_setpoints()
        self._update_loop_status(t)
        dt = time.perf_counter() - t_start
        if n:
            self.step_time_max = max(self.step_time_max, dt)
            self.step_time_sum += dt
            self.step_count += n

    def _update_loop_status(self, t: float) -> None:
        """Closed = the measured aerodynamic wrench drives the model: running, fresh compensated samples, not held."""
        sea = self.sea
        if sea.mode != "running":
            why = f"safe stop: {sea.diverged_reason}"
        elif not self.cfg.aero_enabled:
            why = "aero input disabled (aero.enabled false)"
        elif self.n_wrench == 0 and self.intake.last_tracked is None:
            why = "no balance wrench yet"
        elif sea.aero_stale:
            why = f"balance wrench stale (none for aero.timeout {self.cfg.aero_timeout:g} s)"
        elif self.intake.source.startswith("held"):
            why = f"compensation {self.intake.source}"
        else:
            why = ""
        self.loop_why = why
        if self.loop_status.update(t, not why, why):
            if why:
                self.get_logger().warn(f"HIL loop open: {why}")
            else:
                self.get_logger().info("HIL loop closed: the measured aero wrench drives the sea model")
            self.publish_diagnostics(None, periodic=False)

    def publish_setpoints(self) -> None:
        batch = self.sea.setpoints(t_ref=self.model_time())     # stamped with the wall clock at publish time
        stamp_ns = self.t0_ns + int(round(batch.t * 1e9))
        self.pub_sp.publish(make_trajectory(stamp_ns, self.frame_id, batch.t_offsets, batch.poses, batch.twists,
                                            batch.accels))
        wall = time.monotonic()
        if self._last_pub_wall is not None:
            self.publish_gap_max = max(self.publish_gap_max, wall - self._last_pub_wall)
        self._last_pub_wall = wall
        t_target = batch.t + (batch.delay if batch.mode == "running" else 0.0)
        self.intake.add_setpoint(t_target, batch.poses[0], batch.twists[0], batch.accels[0])
        if batch.mode == "running":
            self.intake.add_published(batch.t, batch.poses[0])
        self.lag.add_setpoint(batch.t, batch.poses[0])
        self.timing_pub.add_reference(batch.t, batch.poses[0], batch.twists[0], batch.accels[0])
        new_clamp = batch.clamped and batch.clamp_reason != self.last_clamp_reason
        if batch.clamped:
            self.last_clamp_reason = batch.clamp_reason
        if batch.mode != self._last_mode or new_clamp:
            self._last_mode = batch.mode
            if batch.mode != "running":
                self.get_logger().error(f"sea_model safe stop: {self.sea.diverged_reason}")
            elif batch.clamped:
                self.get_logger().warn(f"setpoint clamped: {batch.clamp_reason}")
            self.publish_diagnostics(batch, periodic=False)
        self._n_pub += 1
        if self._n_pub % self._state_every:
            return
        st = self.sea.model.state
        js = JointState()
        js.header.stamp = ns_to_stamp(stamp_ns)
        js.name = list(DOF_NAMES) + ["wave_elevation"]
        js.position = [float(v) for v in st[0:6]] + [self.sea.elevation(self.sea.t_full)]
        js.velocity = [float(v) for v in st[6:12]] + [0.0]
        js.effort = [float(v) for v in self.sea.aero_full()] + [0.0]
        self.pub_state.publish(js)

    # ------------------------------------------------------------------ services, diagnostics
    def on_reset(self, request, response):
        self.sea.reset()
        self.t0_ns = self.get_clock().now().nanoseconds
        self.intake.clear()
        self._cmd_prev = None
        self.timing_cmd.clear()
        self.timing_pub.clear()
        self._last_wrench_stamp = None
        self.loop_status.restart_clock()   # model time restarts at 0; the closed/open account goes on
        response.success = True
        response.message = "sea model restarted from rest at the mean pose"
        return response

    def on_safe_stop(self, request, response):
        self.sea.trigger_safe_stop("safe stop requested by service")
        response.success = True
        response.message = "safe stop: hold, then ramp to the mean pose"
        return response

    def publish_diagnostics(self, batch=None, periodic: bool = True) -> None:
        """``hexaglide/sea_model`` on /diagnostics (:func:`.sea_model_diagnostics.sea_model_status`)."""
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [sea_model_status(self)]
        self.pub_diag.publish(arr)
        if periodic:   # periodic report: clamp count per period
            if self.sea.clamp_count == 0:
                self.last_clamp_reason = ""
            self.sea.clamp_count = 0


def usage() -> str:
    """``sea_model --help``: the module's first paragraph and the parameters of config/sea_model.yaml."""
    first = (__doc__ or "").strip().split("\n\n")[0]
    try:
        defaults = dict(_NODE_DEFAULTS)
        defaults.update(_file_defaults("sea_model.yaml"))
    except ConfigError as exc:
        defaults = {"(config/sea_model.yaml not readable)": str(exc)}
    w = max(len(k) for k in defaults)
    return "\n".join([
        "usage: sea_model [--help] [--ros-args -p name:=value ... | --params-file FILE]",
        "       sea_model --offline [--duration S] [--skip S] [--set KEY=VALUE] [--aero-params JSON] [--json FILE] "
        "[--compare CSV]   (sea_model --offline --help)", "", first, "",
        "parameters (defaults from config/sea_model.yaml; docs/sea_model.md explains each):"]
        + [f"  {k:<{w}}  {v}" for k, v in defaults.items()])


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if args is None else args)
    if "--offline" in argv:
        from .sea_model_offline import offline_main
        return offline_main(argv)
    return run_node(SeaModelNode, args, "sea_model", usage=usage)


if __name__ == "__main__":
    sys.exit(main())
