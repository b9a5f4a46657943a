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
import os
import sys
import time
from collections import deque
from typing import Any

# small matrices in a real-time loop on a shared machine: a multi-threaded BLAS only adds contention
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hexaglide_kinematics.configio import ConfigError, load_yaml

from .floater import DOF_NAMES
from .inertial_compensation import InertialCompensator, StateHistory
from .sea_model import LagEstimator, SeaModel, SeaModelConfig
from ..setpoint_msgs import make_trajectory, ns_to_stamp, parse_trajectory, pose_stamped_to_pose

SETPOINT_TOPIC = "/hexaglide/setpoint/trajectory"
AERO_TOPIC = "/hexaglide/sea_model/aero_wrench"
STATE_TOPIC = "/hexaglide/sea_model/floater_state"
DIAG_NAME = "hexaglide/sea_model"

# node-only parameters (not part of SeaModelConfig) and their defaults
_NODE_DEFAULTS: dict[str, Any] = {
    "publish_rate": 100.0, "frame_id": "hexaglide_base", "robot_config": "", "workspace_check": True,
    "workspace_check_every": 5, "diagnostics_period": 1.0, "aero.max_force": 30.0, "aero.max_moment": 60.0,
    "aero.wrench_topic": "/hexaglide/balance/wrench",
    "compensation.inertial": True, "compensation.command_topic": "/hexaglide/platform/command",
    "compensation.command_timeout": 0.2, "compensation.match_timeout": 0.03,
    "compensation.servo_lag": "auto",
    "compensation.tracking_tolerance": 0.003, "compensation.tracking_tolerance_rot": 0.005,
    "compensation.measured_pose_topic": "/hexaglide/platform/pose",
}


def _flatten(d: dict, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _file_defaults(name: str) -> dict[str, Any]:
    data, path = load_yaml(name)
    node = data.get("sea_model", data)
    params = node.get("ros__parameters", node) if isinstance(node, dict) else None
    if not isinstance(params, dict):
        raise ConfigError(f"{path.name}: sea_model.ros__parameters: expected a mapping")
    return _flatten(params)


def wrench_from_msg(msg: WrenchStamped) -> np.ndarray:
    f, m = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, m.x, m.y, m.z], dtype=float)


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
        self.robot = None
        check = None
        try:
            from hexaglide_kinematics import load_robot
            self.robot = load_robot(values["robot_config"] or None)
            if values["workspace_check"]:
                check = lambda poses: self.robot.check(poses).ok  # noqa: E731
        except ConfigError:
            raise
        self.sea = SeaModel(self.cfg, workspace_check=check, check_every=int(values["workspace_check_every"]))
        self.comp = InertialCompensator.from_robot(self.robot) if (self.robot is not None and
                                                                   values["compensation.inertial"]) else None
        self.loop_gain = float("nan")
        if self.robot is not None:
            from .inertial_compensation import inertial_loop_gain, payload_mass_matrix
            mp = payload_mass_matrix(self.robot.balance_wrench, self.cfg.mean_pose)
            self.loop_gain = inertial_loop_gain(mp, self.sea.params.inertia_total, self.cfg.scale)
        self.cmd_hist = StateHistory(span=2.0)
        self.sp_hist = StateHistory(span=2.0)
        self.meas_hist = StateHistory(span=2.0)
        self.n_not_tracking = 0
        self._last_tracked_aero: np.ndarray | None = None
        self.lag = LagEstimator(max_lag=self.cfg.delay_max)
        # lag of the measured platform pose behind the controller's command (servo + measurement)
        self.servo_lag_est = LagEstimator(max_lag=0.1, window=3.0)
        self.servo_lag = 0.0
        sl = str(values["compensation.servo_lag"])
        if sl != "auto":
            try:
                self.servo_lag = float(sl)
            except ValueError:
                raise ConfigError(f"{cfg_file}: compensation.servo_lag: expected 'auto' or a number of seconds, "
                                  f"got {sl!r}") from None
        self.wrench_age = float("nan")
        self.n_wrench = 0
        self.n_wrench_rejected = 0
        self.comp_source = "none"
        self._pending: deque = deque()
        self._ages: deque = deque(maxlen=101)
        self.n_aero_clipped = 0
        self.aero_limit = np.array([values["aero.max_force"]] * 3 + [values["aero.max_moment"]] * 3, dtype=float)
        self.last_aero = np.zeros(6)
        self.publish_period = 1.0 / float(values["publish_rate"])
        self._n_pub = 0
        self._state_every = max(1, int(round(float(values["publish_rate"]) / 20.0)))   # floater state at ~20 Hz
        self._last_mode = "running"
        self._last_clamp_reason = ""
        self.overruns = 0
        self.step_time_max = 0.0
        self.step_time_sum = 0.0
        self.step_count = 0

        best_effort = QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST)
        self.pub_sp = self.create_publisher(MultiDOFJointTrajectory, SETPOINT_TOPIC, 10)
        self.pub_aero = self.create_publisher(WrenchStamped, AERO_TOPIC, 10)
        self.pub_state = self.create_publisher(JointState, STATE_TOPIC, 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.create_subscription(WrenchStamped, values["aero.wrench_topic"], self.on_wrench, best_effort)
        self.create_subscription(MultiDOFJointTrajectory, values["compensation.command_topic"], self.on_command,
                                 best_effort)
        self.create_subscription(PoseStamped, values["compensation.measured_pose_topic"], self.on_measured_pose,
                                 best_effort)
        self.create_service(Trigger, "/hexaglide/sea_model/reset", self.on_reset)
        self.create_service(Trigger, "/hexaglide/sea_model/safe_stop", self.on_safe_stop)
        self.t0_ns = self.get_clock().now().nanoseconds
        # one timer at the publish rate; each tick advances the fixed-step (rate >= 200 Hz) model to the wall clock
        self.create_timer(self.publish_period, self.on_tick)
        if values["diagnostics_period"] > 0:
            self.create_timer(float(values["diagnostics_period"]), self.publish_diagnostics)
        self.create_timer(1.0, self.update_delay)
        p = self.sea.params
        self.get_logger().info(
            f"sea_model ready: {p.name} 1:{self.cfg.scale:g}, {self.cfg.rate:g} Hz, waves {self.cfg.wave_kind}, "
            f"radiation states {self.sea.model.rad.n}, natural periods (model scale) "
            + ", ".join(f"{n} {t / math.sqrt(self.cfg.scale):.2f} s"
                        for n, t in zip(DOF_NAMES, p.natural_periods_coupled()[0]) if math.isfinite(t))
            + f"; inertial loop gain {self.loop_gain:.2f} (payload vs scaled floater inertia; aero low-pass "
            f"{self.cfg.aero_filter_hz:g} Hz); {values['aero.wrench_topic']} -> {SETPOINT_TOPIC}")

    # ------------------------------------------------------------------ time
    def model_time(self, ns: int | None = None) -> float:
        if ns is None:
            ns = self.get_clock().now().nanoseconds
        return (ns - self.t0_ns) * 1e-9

    # ------------------------------------------------------------------ inputs
    def on_wrench(self, msg: WrenchStamped) -> None:
        now_ns = self.get_clock().now().nanoseconds
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        w = wrench_from_msg(msg)
        if not np.all(np.isfinite(w)):
            self.n_wrench_rejected += 1
            return
        age = (now_ns - stamp_ns) * 1e-9
        if stamp_ns == 0 or abs(age) > 1.0:   # unusable stamp: take the receive time
            stamp_ns, age = now_ns, 0.0
        self._ages.append(age)
        self.wrench_age = float(np.median(self._ages))      # robust to executor stalls
        self._pending.append((self.model_time(stamp_ns), w, msg.header))
        self._process_pending(self.model_time(now_ns))

    def _process_pending(self, t_now: float, force: bool = False) -> None:
        """Compensate buffered wrench samples once the commanded state at their stamp is known.

        A sample waits (at most ``compensation.match_timeout``) for a command at or after its stamp, so the
        inertial wrench is removed with the state the rig had when the sample was taken, not a neighbour's."""
        latest = self.cmd_hist.latest_time
        # the controller's command stream exists (recently heard): wait for the command matching each sample
        fresh = latest is not None and t_now - latest < max(2.0, self.values["compensation.command_timeout"])
        while self._pending:
            t_w, w, header = self._pending[0]
            if (self.comp is not None and fresh and latest < t_w - self.servo_lag and not force
                    and t_now - t_w < self.values["compensation.match_timeout"]):
                return                      # wait for the matching command
            self._pending.popleft()
            self._apply_wrench(t_w, w, header, fresh, t_now)

    def _apply_wrench(self, t_w: float, w: np.ndarray, header, fresh: bool, t_now: float) -> None:
        aero = w
        if self.comp is not None:
            # the command the rig is executing at t_w: commanded states lead the measured motion by the servo lag
            t_c = t_w - self.servo_lag
            state = self.cmd_hist.at(t_c, tolerance=self.values["compensation.command_timeout"]) if fresh else None
            self.comp_source = "command"
            meas = self.meas_hist.at(t_w, tolerance=0.1)
            if (state is None and self.cmd_hist.latest_time is not None) or \
                    (meas is None and self.meas_hist.latest_time is not None):
                # the controller's streams exist but do not cover this sample (stalled, stopped): the rig's state
                # is unknown -> hold the last tracked aero input rather than guess
                self._hold_aero(t_now, "held (command/pose stream stale)")
                return
            if state is None:
                # no controller streams at all: own setpoint history, each entry filed at the time the rig is
                # expected to be there (t + delay)
                state = self.sp_hist.at(t_w, tolerance=0.5)
                self.comp_source = "own_setpoints"
            if state is not None and meas is not None:
                d = np.abs(state[0] - meas[0])
                if d[0:3].max() > self.values["compensation.tracking_tolerance"] or \
                        d[3:6].max() > self.values["compensation.tracking_tolerance_rot"]:
                    # the rig does not follow its command (soft start, held, halted, faulted): the command's
                    # inertia is not what the balance sees, and with an inertial loop gain > 1 feeding that error
                    # back would drive the model away. Hold the last tracked aero input instead.
                    self._hold_aero(t_now, "held (rig not tracking its command)")
                    return
            if state is None and meas is not None:
                state = (meas[0], np.zeros(6), np.zeros(6))
                self.comp_source = "measured_pose"
            if state is None:
                p = self.cfg.mean_pose
                state = (p, np.zeros(6), np.zeros(6))
                self.comp_source = "mean_pose"
            aero = self.comp.compensate(w, *state)
        lim = self.aero_limit
        if np.any(np.abs(aero) > lim):
            self.n_aero_clipped += 1
            aero = np.clip(aero, -lim, lim)
        if self.sea.set_aero(aero, t_now):
            if not self.comp_source.startswith("held"):
                self._last_tracked_aero = aero
            self.n_wrench += 1
            self.last_aero = aero
            out = WrenchStamped()
            out.header = header
            out.header.frame_id = self.frame_id
            f, m = out.wrench.force, out.wrench.torque
            f.x, f.y, f.z, m.x, m.y, m.z = (float(v) for v in aero)
            self.pub_aero.publish(out)
        else:
            self.n_wrench_rejected += 1

    def _hold_aero(self, t_now: float, why: str) -> None:
        self.n_not_tracking += 1
        self.comp_source = why
        if self._last_tracked_aero is not None:
            self.sea.set_aero(self._last_tracked_aero, t_now)

    def on_command(self, msg: MultiDOFJointTrajectory) -> None:
        try:
            stamp_ns, frame, t_off, poses, twists, accels = parse_trajectory(msg, fill_missing=0.0)
        except ValueError:
            return
        if not (np.all(np.isfinite(poses[0])) and np.all(np.isfinite(twists[0])) and np.all(np.isfinite(accels[0]))):
            return
        t_c = self.model_time(stamp_ns) + float(t_off[0])
        self.cmd_hist.add(t_c, poses[0], twists[0], accels[0])
        self.servo_lag_est.add_setpoint(t_c, poses[0])
        if self._pending:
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
        self.meas_hist.add(t, pose, np.zeros(6), np.zeros(6))

    def update_delay(self) -> None:
        if self.values["compensation.servo_lag"] == "auto":
            lag = self.servo_lag_est.update()
            if lag is not None:
                self.servo_lag = lag
        if self.cfg.delay_mode != "auto":
            return
        lag = self.lag.update()
        if lag is None:
            return
        age = 0.0 if math.isnan(self.wrench_age) else max(self.wrench_age, 0.0)
        target = min(lag + age + self.sea.filter_delay, self.cfg.delay_max)
        self.sea.delay = 0.7 * self.sea.delay + 0.3 * target

    # ------------------------------------------------------------------ loop
    def on_tick(self) -> None:
        t = self.model_time()
        t_start = time.perf_counter()
        if self._pending:
            self._process_pending(t)
        n = self.sea.advance_to(t, max_steps=50)
        if self.sea.t + self.cfg.dt < t:        # fell behind by more than 50 steps: skip ahead, count it
            self.overruns += 1
            self.sea.t = t
        self.publish_setpoints()
        dt = time.perf_counter() - t_start
        if n:
            self.step_time_max = max(self.step_time_max, dt)
            self.step_time_sum += dt
            self.step_count += n

    def publish_setpoints(self) -> None:
        batch = self.sea.setpoints(t_ref=self.model_time())     # stamped with the wall clock at publish time
        stamp_ns = self.t0_ns + int(round(batch.t * 1e9))
        self.pub_sp.publish(make_trajectory(stamp_ns, self.frame_id, batch.t_offsets, batch.poses, batch.twists,
                                            batch.accels))
        t_target = batch.t + (batch.delay if batch.mode == "running" else 0.0)
        self.sp_hist.add(t_target, batch.poses[0], batch.twists[0], batch.accels[0])
        self.lag.add_setpoint(batch.t, batch.poses[0])
        new_clamp = batch.clamped and batch.clamp_reason != self._last_clamp_reason
        if batch.clamped:
            self._last_clamp_reason = batch.clamp_reason
        if batch.mode != self._last_mode or new_clamp:
            self._last_mode = batch.mode
            if batch.mode != "running":
                self.get_logger().error(f"sea_model safe stop: {self.sea.diverged_reason}")
            elif batch.clamped:
                self.get_logger().warn(f"setpoint clamped: {batch.clamp_reason}")
            self.publish_diagnostics(batch)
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
        self.cmd_hist.clear()
        self.sp_hist.clear()
        response.success = True
        response.message = "sea model restarted from rest at the mean pose"
        return response

    def on_safe_stop(self, request, response):
        self.sea.trigger_safe_stop("safe stop requested by service")
        response.success = True
        response.message = "safe stop: hold, then ramp to the mean pose"
        return response

    def publish_diagnostics(self, batch=None) -> None:
        st = DiagnosticStatus()
        st.name = DIAG_NAME
        st.hardware_id = "hexaglide"
        mode = self.sea.mode
        if mode != "running":
            st.level = DiagnosticStatus.ERROR
            st.message = f"safe stop ({mode}): {self.sea.diverged_reason}"
        elif self.sea.clamp_count > 0:
            st.level = DiagnosticStatus.WARN
            st.message = f"setpoints clamped: {self._last_clamp_reason}"
        elif self.cfg.aero_enabled and self.sea.aero_stale:
            st.level = DiagnosticStatus.WARN
            st.message = "no fresh balance wrench: aerodynamic input 0"
        else:
            st.level = DiagnosticStatus.OK
            st.message = "running"
        kv = dict(self.sea.status())
        kv.update({
            "wrench_samples": str(self.n_wrench), "wrench_rejected": str(self.n_wrench_rejected),
            "aero_clipped": str(self.n_aero_clipped), "aero_samples_held": str(self.n_not_tracking),
            "wrench_age_s": f"{self.wrench_age:.4f}", "inertial_compensation_source": self.comp_source,
            "measured_lag_s": "n/a" if self.lag.lag is None else f"{self.lag.lag:.4f}",
            "servo_lag_s": f"{self.servo_lag:.4f}",
            "overruns": str(self.overruns), "inertial_loop_gain": f"{self.loop_gain:.3f}",
            "aero_filter_delay_s": f"{self.sea.filter_delay:.4f}",
            "tick_compute_mean_us": f"{1e6 * self.step_time_sum / max(self.step_count, 1):.1f}",
            "tick_compute_max_us": f"{1e6 * self.step_time_max:.1f}",
            "aero_wrench_model": " ".join(f"{v:.4g}" for v in self.last_aero),
        })
        st.values = [KeyValue(key=k, value=v) for k, v in kv.items()]
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self.pub_diag.publish(arr)
        if batch is None:   # periodic report: clamp count per period
            if self.sea.clamp_count == 0:
                self._last_clamp_reason = ""
            self.sea.clamp_count = 0


def main(args: list[str] | None = None) -> int:
    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    try:
        node = SeaModelNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as e:
        print(f"sea_model: configuration error: {e}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
