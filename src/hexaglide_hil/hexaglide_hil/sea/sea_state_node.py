"""`sea_state` node: wave-motion setpoints (pose + twist + acceleration) for the Hexaglide controller.

In the namespace ``/hexaglide`` (relative names), publishes ``trajectory_msgs/MultiDOFJointTrajectory`` on
``setpoint/trajectory`` (point 0 = now, then future points every ``preview_step_s`` up to ``preview_horizon_s`` so
the controller can compensate its loop delay) and ``geometry_msgs/PoseStamped`` on ``setpoint/pose`` at ``rate_hz``
(default 100 Hz), status ``sea_state: setpoints`` on ``/diagnostics``. Parameters (:data:`PARAMS`, ``sea_state
--help``) are typed, described and read-only: the motion is checked once, before it starts. The source (thesis motion law, regular wave, JONSWAP sea state, CSV playback) is built from the
parameters (config/sea_state.yaml; embedded default: JONSWAP Hs 6 m, Tp 10 s at 1:75) and the whole motion is checked
against the robot's limits BEFORE anything is published: a refused motion logs the reason, publishes an ERROR
diagnostic, and the process exits with code 2.

Timing: a wall-clock timer triggers publishing; the setpoint is computed from the steady-clock time elapsed since the
motion started, so late or dropped timer ticks never distort the motion. Until the motion starts (first subscriber,
``start_delay``, or the ``~/start`` service (``/hexaglide/sea_state/start``) when ``autostart`` is false) the start pose is held
and published at rest. A finite motion ends at rest (cosine ramp-out); then publishing stops (exit 0 when
``exit_when_done``).
"""
from __future__ import annotations

from hexaglide_drivers.blas_threads import use_single_threaded_blas

use_single_threaded_blas()      # before numpy loads (hexaglide_drivers.blas_threads says why)

import copy  # noqa: E402
import sys
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hexaglide_kinematics import names
from hexaglide_kinematics.clock_offset import ClockOffset
from hexaglide_kinematics.configio import ConfigError, deep_merge
from hexaglide_kinematics.ros_node import (PROCESS_NICE, PROCESS_NICE_PARAM_DOC, Param, declare_params, flatten,
                                          reject_unless, run_node, unflatten, yaml_defaults)

from ..setpoint_msgs import BASE_FRAME, make_pose_stamped, make_trajectory
from .feasibility import MotionRefused, controller_limits, ensure_feasible
from .setpoint_sources import build_source
from .source_base import SetpointSource

EXIT_REFUSED = 2
EXIT_CONFIG = 3

# Embedded defaults (= config/sea_state.yaml). Nested keys become dotted ROS parameter names.
DEFAULTS: dict[str, Any] = {
    "source": "jonswap", "preset": "", "rate_hz": 100.0, "preview_horizon_s": 0.2, "preview_step_s": 0.01,
    "frame_id": BASE_FRAME, "publish_pose": True, "duration": 600.0, "ramp_time": 5.0, "ramp_out_time": -1.0,
    "offset": [0.0] * 6, "autostart": True, "wait_for_subscribers": True, "start_delay": 0.0,
    "exit_when_done": False, "robot_config": "", "check_dt": 0.01, "limit_fraction": 0.9,
    "slider_velocity_limit": 0.0, "slider_acceleration_limit": 0.0, "controller_config": "controller.yaml",
    "diagnostics_period": 1.0, "process_nice": -5,
    "refusal_linger_s": 3.0,
    "scale": 75.0, "rao": "raos/spar_oc3_illustrative.yaml", "reference_point_offset": [0.0, 0.0, 10.0],
    "motion_law": {"name": "law1", "frequency": 0.7, "amplitude": 0.0},
    "regular": {"height": 6.0, "period": 10.0, "phase": 0.0, "depth": 320.0},
    "jonswap": {"hs": 6.0, "tp": 10.0, "gamma": 0.0, "seed": 1, "depth": 320.0, "f_min": 0.0, "f_max": 0.0,
                "n_components": 0},
    "csv": {"file": "", "angle_unit": "rad", "smoothing_window": 0.05, "scale": 1.0},
    "identification": {"design": "", "seed": 1, "period": 10.0, "per_dof": 3, "force_limit": 1000.0},
}
#: description and range of every parameter (config/sea_state.yaml explains them at length; docs/sea_states.md)
_DOC: dict[str, tuple[str, tuple[float, float] | None]] = {
    "source": ("motion_law | regular | jonswap | csv | identification", None),
    "preset": ("config/sea_states/<name>.yaml whose keys replace the defaults ('' = none)", None),
    "rate_hz": ("[Hz] publish rate of the setpoint topics", (0.5, 2000.0)),
    "preview_horizon_s": ("[s] future points in each trajectory message up to this far ahead (0 = none)", (0.0, 5.0)),
    "preview_step_s": ("[s] spacing of the future points", (1e-4, 1.0)),
    "frame_id": ("frame of the setpoints (the controller rejects any other)", None),
    "publish_pose": ("also publish setpoint/pose (PoseStamped)", None),
    "duration": ("[s] motion length (<= 0: endless, motion_law only)", (-1.0e9, 1.0e9)),
    "ramp_time": ("[s] cosine ramp-in", (0.0, 3600.0)),
    "ramp_out_time": ("[s] cosine ramp-out at the end (< 0: same as ramp_time)", (-1.0, 3600.0)),
    "offset": ("[m, m, m, rad, rad, rad] mean pose about the home pose", None),
    "autostart": ("false: hold the start pose until ~/start is called", None),
    "wait_for_subscribers": ("start the motion clock only once the trajectory topic has a subscriber", None),
    "start_delay": ("[s] extra wait holding the start pose before the motion clock starts", (0.0, 3600.0)),
    "exit_when_done": ("exit (code 0) once a finite motion has been published to its end", None),
    "robot_config": ("robot model ('' = hexaglide.yaml)", None),
    "check_dt": ("[s] sample step of the whole-motion feasibility check before start", (1e-4, 1.0)),
    "limit_fraction": ("usable fraction of the slider velocity/acceleration limits", (0.01, 1.0)),
    "slider_velocity_limit": ("[m/s] override of the robot model's limit (0 = robot model)", (0.0, 100.0)),
    "slider_acceleration_limit": ("[m/s^2] override (0 = robot model)", (0.0, 1000.0)),
    "controller_config": ("limits as the controller commands them ('' = robot model)", None),
    "diagnostics_period": ("[s] between sea_state: setpoints statuses", (0.1, 3600.0)),
    PROCESS_NICE: (PROCESS_NICE_PARAM_DOC, (-20, 19)),
    "refusal_linger_s": ("[s] keep publishing the ERROR status this long before exiting", (0.0, 600.0)),
    "scale": ("Froude length scale 1:scale (full -> model)", (1.0, 1000.0)),
    "rao": ("RAO table (config/raos/...)", None),
    "reference_point_offset": ("[m, full scale] RAO reference point -> point the TCP represents", None),
    "motion_law.name": ("law1, law2, law2_constant_yaw (Table 2-3), mov_x ... mov_gamma (Table 4-1)", None),
    "motion_law.frequency": ("[Hz]", (0.0, 100.0)),
    "motion_law.amplitude": ("[m or rad] of the moving coordinate (0 = thesis value)", None),
    "regular.height": ("[m] H, full scale", None),
    "regular.period": ("[s] T, full scale", None),
    "regular.phase": ("[rad]", None),
    "regular.depth": ("[m] full scale (0 = deep water)", None),
    "jonswap.hs": ("[m] significant wave height, full scale", None),
    "jonswap.tp": ("[s] peak period, full scale", None),
    "jonswap.gamma": ("peak shape (0 = IEC 61400-3 default from Tp/sqrt(Hs))", None),
    "jonswap.seed": ("random phases", (0, 2**31 - 1)),
    "jonswap.depth": ("[m] full scale (0 = deep water)", None),
    "jonswap.f_min": ("[Hz] full scale (0 = 0.5/Tp)", None),
    "jonswap.f_max": ("[Hz] full scale (0 = 3/Tp)", None),
    "jonswap.n_components": ("(0 = enough that the record does not repeat within the duration)", (0, 1_000_000)),
    "csv.file": ("CSV with header t,x,y,z,roll,pitch,yaw [+ derivatives]", None),
    "csv.angle_unit": ("rad | deg", None),
    "csv.smoothing_window": ("[s] Savitzky-Golay window for derivatives not in the file", None),
    "csv.scale": ("1: model scale; n > 1: full scale, Froude scaled 1:n", None),
    "identification.design": ("excitation design file ('' = design at start-up from the seed; docs/identification.md)",
                              None),
    "identification.seed": ("seed of the excitation design", (0, 2**31 - 1)),
    "identification.period": ("[s] period of the Fourier series (design at start-up)", (1.0, 3600.0)),
    "identification.per_dof": ("harmonics per pose coordinate (design at start-up)", (1, 10)),
    "identification.force_limit": ("[N] slider force the design keeps 70 % of (drives.yaml drives.max_force)",
                                   (1.0, 1.0e6)),
}
#: keys describing the sea state itself (what a preset may replace)
SEA_KEYS = ("source", "duration", "ramp_time", "ramp_out_time", "offset", "scale", "rao", "reference_point_offset",
            "motion_law", "regular", "jonswap", "csv", "identification")


def _given(cfg: dict) -> dict[str, Any]:
    """Sea-state parameters whose values differ from the embedded defaults (flattened, dotted keys)."""
    flat_def = flatten(DEFAULTS)
    return {k: v for k, v in flatten({k: cfg[k] for k in SEA_KEYS}).items() if v != flat_def.get(k)}


def sea_spec(cfg: dict, preset: dict | None = None, where: str = "preset") -> dict:
    """The sea-state spec for :func:`build_source`: embedded defaults < preset < parameters set to non-defaults."""
    spec = {k: copy.deepcopy(cfg[k]) for k in SEA_KEYS}
    if not preset:
        return spec
    unknown = sorted(set(preset) - set(SEA_KEYS))
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; expected some of {list(SEA_KEYS)}")
    merged = deep_merge({k: copy.deepcopy(DEFAULTS[k]) for k in SEA_KEYS}, preset)
    return deep_merge(merged, SeaStateNode._nest(_given(cfg)))


PARAMS = tuple(Param(name, default, *_DOC[name]) for name, default in flatten(DEFAULTS).items())
NODE = "sea_state"


class SeaStateNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE, namespace=names.DEFAULT_NAMESPACE)
        self.exit_code: int | None = None
        self.state = "init"
        self.message = ""
        self.source: SetpointSource | None = None
        self.cfg = {"refusal_linger_s": DEFAULTS["refusal_linger_s"]}
        self.diag_pub = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, 10)
        try:
            try:
                yaml = yaml_defaults("sea_state.yaml", NODE)
            except ConfigError:              # no installed config: the embedded defaults (= config/sea_state.yaml)
                yaml = {}
            self.cfg = self._nest(declare_params(self, PARAMS, yaml))
            reject_unless(self, {})
            self._setup()
        except MotionRefused as exc:
            self._refuse(str(exc), EXIT_REFUSED)
            return
        except Exception as exc:  # config errors (ConfigError names the key), bad CSV, ...
            self._refuse(f"cannot build the sea state: {exc}", EXIT_CONFIG)
            return

    # ------------------------------------------------------------------ setup
    @staticmethod
    def _nest(flat: dict[str, Any]) -> dict[str, Any]:
        """Dotted parameters -> nested spec; array values (tuples, array.array) as lists."""
        return unflatten({k: list(v) if isinstance(v, (list, tuple)) or hasattr(v, "tolist") else v
                          for k, v in flat.items()})

    def _setup(self) -> None:
        from hexaglide_kinematics import load_robot
        from hexaglide_kinematics.configio import load_yaml

        cfg = self.cfg
        spec = sea_spec(cfg)
        if cfg["preset"]:
            data, path = load_yaml(cfg["preset"] if "/" in cfg["preset"] or cfg["preset"].endswith(".yaml")
                                   else f"sea_states/{cfg['preset']}.yaml")
            data = data.get("sea_state", data)
            spec = sea_spec(cfg, data, where=path.name)
            given = sorted(_given(cfg))
            self.get_logger().info(f"preset {path}" + (f", overridden by parameters {given}" if given else ""))
        self.rate = float(cfg["rate_hz"])
        if not (0.5 <= self.rate <= 2000.0):
            raise ValueError(f"rate_hz: expected a number in [0.5, 2000] Hz, got {self.rate}")
        horizon, step = float(cfg["preview_horizon_s"]), float(cfg["preview_step_s"])
        if horizon < 0 or (horizon > 0 and step <= 0) or horizon > 5.0:
            raise ValueError(f"preview_horizon_s / preview_step_s: expected 0 <= horizon <= 5 s and step > 0, "
                             f"got {horizon}, {step}")
        n_prev = int(np.floor(horizon / step + 1e-9)) if horizon > 0 else 0
        self.offsets = np.arange(n_prev + 1) * (step if n_prev else 0.0)
        self.frame_id = str(cfg["frame_id"])
        robot = load_robot(cfg["robot_config"] or None)
        self.robot = robot
        self.source = build_source(spec, robot, where="sea_state")
        v_lim, a_lim = cfg["slider_velocity_limit"] or None, cfg["slider_acceleration_limit"] or None
        if cfg["controller_config"] and (v_lim is None or a_lim is None):
            try:   # check against what the controller will actually command (its limit_scale / overrides)
                cv, ca, where = controller_limits(robot, cfg["controller_config"])
                v_lim = cv if v_lim is None else v_lim
                a_lim = ca if a_lim is None else a_lim
                self.get_logger().info(f"slider limits from {where}: v {np.round(cv, 3).tolist()} m/s, "
                                       f"a {np.round(ca, 3).tolist()} m/s^2")
            except Exception as exc:   # no controller config installed: the robot model's limits
                self.get_logger().warn(f"controller limits not read ({exc}); using the robot model's limits")
        t0 = time.monotonic()
        rep = ensure_feasible(robot, self.source, dt=float(cfg["check_dt"]), fraction=float(cfg["limit_fraction"]),
                              velocity=v_lim, acceleration=a_lim)
        self.get_logger().info(f"{rep.message} (checked in {time.monotonic() - t0:.2f} s)")
        self.message = rep.message
        self.traj_pub = self.create_publisher(MultiDOFJointTrajectory, names.SETPOINT_TRAJECTORY,
                                              QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                                         history=HistoryPolicy.KEEP_LAST))
        self.pose_pub = self.create_publisher(PoseStamped, names.SETPOINT_POSE, 10) if cfg["publish_pose"] else None
        self.start_srv = self.create_service(Trigger, "~/start", self._on_start)
        self.stop_srv = self.create_service(Trigger, "~/stop", self._on_stop)
        self.state = "waiting"
        self.t_start: float | None = None      # steady-clock time of motion t = 0
        self.t_hold = 0.0                       # motion time held while waiting / after stop
        self.start_requested = bool(cfg["autostart"])
        self.ready_since: float | None = None
        self.ticks = 0
        self.late_ticks = 0
        self.last_tick: float | None = None
        # the stamp of a message is the ROS time of the SAME monotonic reading its motion time comes from
        self._ros_clock = ClockOffset(lambda: self.get_clock().now().nanoseconds * 1e-9)
        self._now = 0.0
        self.timer = self.create_timer(1.0 / self.rate, self._tick)
        self.diag_timer = self.create_timer(max(0.1, float(cfg["diagnostics_period"])), self._publish_diagnostics)
        self.get_logger().info(f"publishing {self.source.describe()} at {self.rate:g} Hz with "
                               f"{len(self.offsets) - 1} preview point(s) up to {self.offsets[-1]:.3f} s")

    # ------------------------------------------------------------------ refusal
    def _refuse(self, text: str, code: int) -> None:
        self.state = "refused"
        self.message = text
        self.exit_code = code
        self.get_logger().error(text)
        # give /diagnostics subscribers time to discover us and see the refusal before exiting
        linger = self.cfg.get("refusal_linger_s", 3.0)
        self._refuse_left = max(1, int(round(float(linger) / 0.25))) if isinstance(linger, (int, float)) else 12
        self.create_timer(0.25, self._refuse_tick)
        self._publish_diagnostics()

    def _refuse_tick(self) -> None:
        self._publish_diagnostics()
        self._refuse_left -= 1
        if self._refuse_left <= 0:
            raise SystemExit(self.exit_code)

    # ------------------------------------------------------------------ services
    def _on_start(self, request, response):
        if self.state in ("waiting",):
            self.start_requested = True
            response.success, response.message = True, "sea state starts"
        else:
            response.success, response.message = False, f"cannot start: state is {self.state}"
        return response

    def _on_stop(self, request, response):
        if self.state == "running":
            # freeze: hold the current pose at rest; the controller's stall handling is not needed
            self.t_hold = self._motion_time(time.monotonic())
            self.state = "stopped"
            response.success, response.message = True, f"stopped at t = {self.t_hold:.3f} s (holding at rest)"
        else:
            response.success, response.message = False, f"nothing to stop: state is {self.state}"
        return response

    # ------------------------------------------------------------------ publishing
    def _motion_time(self, now: float) -> float:
        return 0.0 if self.t_start is None else now - self.t_start

    def _tick(self) -> None:
        now = time.monotonic()
        self._now = now
        self._ros_clock.update()
        if self.last_tick is not None and now - self.last_tick > 1.5 / self.rate:
            self.late_ticks += 1
        self.last_tick = now
        src = self.source
        if self.state == "waiting":
            subs_ok = (not self.cfg["wait_for_subscribers"]) or self.traj_pub.get_subscription_count() > 0 or (
                self.pose_pub is not None and self.pose_pub.get_subscription_count() > 0)
            if self.start_requested and subs_ok:
                if self.ready_since is None:
                    self.ready_since = now
                if now - self.ready_since >= float(self.cfg["start_delay"]):
                    self.t_start = now
                    self.state = "running"
                    self.get_logger().info("motion started")
            self._publish(0.0, at_rest=True)
            return
        if self.state == "stopped":
            self._publish(self.t_hold, at_rest=True)
            return
        if self.state != "running":
            return
        t = self._motion_time(now)
        if src.duration is not None and t >= src.duration:
            self._publish(src.duration, at_rest=True)
            self.state = "done"
            self.timer.cancel()
            self.get_logger().info(f"motion finished after {src.duration:.3f} s ({self.ticks} messages, "
                                   f"{self.late_ticks} late ticks)")
            self._publish_diagnostics()
            if self.cfg["exit_when_done"]:
                # the last (at rest) setpoint reaches every reliable subscriber before the process goes (bounded)
                for pub in (self.traj_pub, self.pose_pub, self.diag_pub):
                    if pub is not None:
                        pub.wait_for_all_acked(Duration(seconds=1.0))
                self.exit_code = 0
                raise SystemExit(0)
            return
        self._publish(t)

    def _publish(self, t: float, at_rest: bool = False) -> None:
        # the stamp goes with the content: the ROS time of the tick's monotonic reading (a separate clock read
        # here would add whatever the scheduler put in between as jitter of the stamp against the motion time)
        stamp_ns = int(round(self._ros_clock.to_other(self._now) * 1e9))
        if at_rest:
            pose, _, _ = self.source.sample(np.array([t]))
            k = len(self.offsets)
            poses = np.repeat(pose, k, axis=0)
            twists = np.zeros((k, 6))
            accels = np.zeros((k, 6))
        else:
            poses, twists, accels = self.source.sample(t + self.offsets)
        self.traj_pub.publish(make_trajectory(stamp_ns, self.frame_id, self.offsets, poses, twists, accels))
        if self.pose_pub is not None:
            self.pose_pub.publish(make_pose_stamped(stamp_ns, self.frame_id, poses[0]))
        self.ticks += 1

    def _publish_diagnostics(self) -> None:
        level = {"refused": DiagnosticStatus.ERROR}.get(self.state, DiagnosticStatus.OK)
        st = DiagnosticStatus(level=level, name="sea_state: setpoints", hardware_id="hexaglide")
        st.message = self.message if self.state == "refused" else f"{self.state}"
        values = {"state": self.state, "detail": self.message}
        if self.source is not None:
            values["source"] = self.source.describe()
            values["duration_s"] = "endless" if self.source.duration is None else f"{self.source.duration:.3f}"
        if self.state in ("running", "stopped", "done", "waiting") and self.source is not None:
            t = self.t_hold if self.state == "stopped" else (
                self.source.duration if self.state == "done" else self._motion_time(time.monotonic()))
            values.update(t_motion_s=f"{t:.3f}", messages=str(self.ticks), late_ticks=str(self.late_ticks),
                          rate_hz=f"{self.rate:g}")
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [st]
        self.diag_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    return run_node(SeaStateNode, args, NODE, params=PARAMS)

if __name__ == "__main__":
    sys.exit(main())
