"""``controller`` node: the ROS adapter of the HIL motion controller; the cycle runs in its real-time core.

The node starts the core (:mod:`hexaglide_hil.control.core`, a child process without rclpy) and never takes part
in the cycle. It

- validates setpoint messages (``setpoint/trajectory`` MultiDOFJointTrajectory, ``setpoint/pose`` PoseStamped)
  with the safety supervisor and hands the prepared setpoint to the core (a seqlock slot in shared memory);
- turns services into core commands and answers when the core reports the outcome (asynchronous service
  callbacks: no executor thread waits): ``~/home``, ``~/arm``, ``~/disarm``, ``~/estop``, ``~/recover``,
  ``~/park`` (std_srvs/Trigger), ``~/reset_statistics``; the e-stop topic ``estop`` (std_msgs/Bool);
- drains every cycle's record (``cycle_topics``: ``sliders/state`` and ``sliders/command`` carry every one of them,
  stamped with its cycle time) and publishes ``platform/pose`` (FK of the measured sliders), ``platform/command``,
  ``sliders/state``, ``sliders/command``, ``sliders/feedforward``, ``joint_states``, ``tracking_error``
  (PoseStamped of the measured platform in the delay-aligned commanded frame), ``controller/state`` (latched) and
  ``markers``, ``robot_description`` (latched), ``/tf`` and ``/tf_static`` (control/robot_state.py), and
  ``/diagnostics`` (``controller: state | timing | setpoints | tracking | slider_N | bus``);
- watches the core: if it dies, the drives quick-stop by themselves (SYNC and heartbeat loss), the node reports it
  on /diagnostics and exits with code 3. On SIGINT/SIGTERM it asks the core to soft-park and disable, then stops.
"""
from __future__ import annotations

import json
import sys
import time
from typing import Any

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from hexaglide_drivers.config import load_drive_config, parse_overrides
from hexaglide_drivers.rt_process import RtChild
from hexaglide_kinematics import load_robot, warmup
from hexaglide_kinematics import names
from hexaglide_kinematics import rotations as rot
from hexaglide_kinematics.configio import ConfigError
from hexaglide_kinematics.ros_node import declare_params, reject_unless, run_node, unflatten, yaml_defaults

from .. import setpoint_msgs as spm
from . import channels as ch
from . import controller_diagnostics as diag
from .controller_config import ControllerConfig
from .controller_params import CONTROLLER_KEYS, CONTROLLER_PARAMS, NODE_PARAMS
from .markers import robot_markers
from .robot_state import RobotStatePublisher
from .setpoints import FEEDFORWARD_MODES, PoseDifferentiator, SetpointValidator, pack_setpoint, setpoint_capacity
from .supervisor import Setpoint, Supervisor
from .telemetry import TimingStats, TrackingStats, pose_error

NODE = diag.NODE
EXIT_CORE_DIED = 3
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: setpoints: only the newest matters (depth 1: a queue would hand the cycle stale ones after a hiccup), and best
#: effort: with a reliable reader the adapter saw no trajectory for 80-110 ms on a loaded machine while others
#: received every one, and the stall timeout stopped the rig (docs/controller.md, "Setpoint QoS")
SETPOINT_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def _type_name(msg_type: Any) -> str:
    """ROS type name of a message class: geometry_msgs/msg/PoseStamped."""
    module = msg_type.__module__.split(".")
    return f"{module[0]}/{module[1]}/{msg_type.__name__}"


class ControllerNode(Node):
    """Thin ROS adapter around the real-time core (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE, namespace=names.DEFAULT_NAMESPACE)
        self.p = declare_params(self, CONTROLLER_PARAMS + NODE_PARAMS, yaml_defaults("controller.yaml", NODE))
        ctl_params = {k: self.p[k] for k in CONTROLLER_KEYS}
        self.cfg = ControllerConfig.from_dict(unflatten(ctl_params), "controller parameters")
        overrides = parse_overrides(self.p["drive_overrides"])
        bus = {k: self.p[f"bus_{k}"] for k in ("interface", "channel", "port") if self.p[f"bus_{k}"]}
        if bus:
            overrides["bus"] = {**overrides.get("bus", {}), **bus}
        self.dcfg = load_drive_config(self.p["drive_config"], overrides=overrides or None)
        self.robot = load_robot(self.cfg.robot_config, payload=self.cfg.include_payload)
        warmup(self.robot)           # the first setpoint must not wait for a kernel to compile
        self.dt = float(self.dcfg.cycle_period)
        limits = self.cfg.slider_limits(self.robot)
        self.supervisor = Supervisor(self.robot, limits, self.cfg.supervisor, self.dt)
        self.validator = SetpointValidator(self.robot, self.supervisor, self.cfg, time.time)
        self.prefix = self.p["frame_prefix"]
        self.exit_code = 0
        self._pose_diff = PoseDifferentiator()
        self._meas_pose = np.asarray(self.robot.home_pose, dtype=float).copy()
        self._sp_buf = np.zeros(setpoint_capacity())
        self._msg_id = 0
        self._cmd_id = 0
        self._pending: dict[int, tuple[Future, float]] = {}
        self._status_buf = np.zeros(ch.STATUS_SIZE)
        self._text_buf = np.zeros(ch.TEXT_CAPACITY)
        self.status: dict[str, Any] = {}
        self.text: dict[str, Any] = {}
        self._last_rec: ch.Records | None = None
        self._last_state = ""
        self._core_dead_at: float | None = None
        self._last_reject_log = 0.0
        self.timing = TimingStats(self.dt, self.dcfg.deadline_tolerance)
        self.tracking = TrackingStats()
        self.core = RtChild("hexaglide_hil.control.core", [
            "--controller-params", json.dumps(ctl_params), "--drive-config", self.p["drive_config"],
            "--drive-overrides", json.dumps(overrides), "--park-timeout", str(self.p["park_timeout"]),
            "--adapter-timeout", str(self.p["core_timeout"]), "--boot-retry", str(self.p["boot_retry_period"])],
            ch.core_layout(), "core")
        if not self.core.wait_attached(60.0):
            code = self.core.stop()
            raise ConfigError(f"the real-time core did not start (exit {code})")
        self._auto = ["home"] * bool(self.p["auto_home"] or self.p["auto_arm"]) + ["arm"] * bool(self.p["auto_arm"])

        self._setpoint_topics = {}
        for msg_type, topic, cb in ((MultiDOFJointTrajectory, names.SETPOINT_TRAJECTORY, self._on_trajectory),
                                    (PoseStamped, names.SETPOINT_POSE, self._on_pose)):
            sub = self.create_subscription(msg_type, topic, cb, SETPOINT_QOS)
            self._setpoint_topics[sub.topic_name] = _type_name(msg_type)
        self._foreign: dict[str, str] = {}          # publisher (node) -> what is wrong with it
        self._strangers: list[str] = []             # nodes publishing setpoints that are not allowed to
        self.create_timer(1.0, self._check_publishers)
        self.create_subscription(Bool, names.ESTOP, self._on_estop_topic, 10)
        # the service coroutines wait for the core's reply in a group of their own, so the timer that resolves
        # the replies (default group) keeps running meanwhile
        services = ReentrantCallbackGroup()
        for name in ("home", "arm", "disarm", "estop", "recover", "park"):
            self.create_service(Trigger, f"~/{name}", self._make_service(name), callback_group=services)
        self.create_service(Trigger, "~/reset_statistics", self._srv_reset_statistics)
        self.pub_pose = self.create_publisher(PoseStamped, names.PLATFORM_POSE, 10)
        self.pub_cmd = self.create_publisher(MultiDOFJointTrajectory, names.PLATFORM_COMMAND, 10)
        self.pub_state = self.create_publisher(JointState, names.SLIDERS_STATE, 10)
        self.pub_slider_cmd = self.create_publisher(JointState, names.SLIDERS_COMMAND, 10)
        self.pub_ff = self.create_publisher(JointState, names.SLIDERS_FEEDFORWARD, 10)
        self.pub_joints = self.create_publisher(JointState, names.JOINT_STATES, 10)
        self.pub_err = self.create_publisher(PoseStamped, names.TRACKING_ERROR, 10)
        self.pub_ctl_state = self.create_publisher(String, names.CONTROLLER_STATE, LATCHED)
        self.pub_diag = self.create_publisher(DiagnosticArray, names.DIAGNOSTICS, 10)
        self.pub_markers = self.create_publisher(MarkerArray, names.MARKERS, 1)
        self.robot_state = RobotStatePublisher(self, self.robot, self.prefix, self.dcfg.max_force)
        self.create_timer(0.01, self._drain)
        self.create_timer(1.0 / self.p["publish_rate"], self._publish)
        if self.p["marker_rate"] > 0:
            self.create_timer(1.0 / self.p["marker_rate"], self._publish_markers)
        self.create_timer(1.0 / self.p["diagnostics_rate"], self._publish_diagnostics)
        reject_unless(self, {"feedforward": self._on_feedforward})
        self.get_logger().info(
            f"controller: {self.cfg.feedforward} feedforward, cycle {self.dt * 1e3:.1f} ms on "
            f"{self.dcfg.bus.describe()}, real-time core pid {self.core.pid}")

    # -------------------------------------------------------------------- core commands
    def _command(self, name: str, arg: float = 0.0) -> int:
        self._cmd_id += 1
        row = np.array([self._cmd_id, ch.COMMAND_CODE[name], arg, 0.0])
        if not self.core.region["commands"].push(row):
            raise RuntimeError("command queue to the core is full")
        return self._cmd_id

    async def _call(self, name: str, arg: float = 0.0) -> tuple[bool, str]:
        """Send a command and wait (without holding the executor) for the core's reply or the timeout."""
        if not self.core.alive():
            return False, "the real-time core is not running"
        try:
            cid = self._command(name, arg)
        except RuntimeError as e:
            return False, str(e)
        fut = Future()
        self._pending[cid] = (fut, time.monotonic() + self.p["service_timeout"])
        return await fut

    def _make_service(self, name: str):
        async def srv(req, resp):
            resp.success, resp.message = await self._call(name)
            return resp
        return srv

    def _srv_reset_statistics(self, req, resp):
        self.tracking.reset()
        self.timing = TimingStats(self.dt, self.dcfg.deadline_tolerance)
        resp.success, resp.message = True, "tracking and timing statistics reset"
        return resp

    def _on_estop_topic(self, msg: Bool) -> None:
        if msg.data:
            self._command("estop")
            self.get_logger().warning("E-STOP from the estop topic")

    def _on_feedforward(self, value: Any) -> str:
        if value not in FEEDFORWARD_MODES:
            return f"feedforward: expected one of {FEEDFORWARD_MODES}, got {value!r}"
        self.validator.set_feedforward(value)
        self._command("feedforward", FEEDFORWARD_MODES.index(value))
        return ""

    # -------------------------------------------------------------------- setpoints
    def _reject(self, reason: str) -> None:
        now = time.monotonic()
        if now - self._last_reject_log > 1.0:
            self._last_reject_log = now
            self.get_logger().warning(f"setpoint rejected: {reason}")

    def _submit(self, sp: Setpoint) -> None:
        if self._strangers:
            self._refuse(f"refused while {', '.join(self._strangers)} publishes setpoints (not allowed)")
            return
        if self.status.get("state", "disarmed") in ("disarmed", "parked", "estop", "fault"):
            self.supervisor._count("ignored_not_armed")     # only an armed rig takes setpoints
            return
        v = self.validator.validate(sp)
        if not v.ok:
            if not v.reason.startswith(("ignored", "skipped")):
                self._reject(v.reason)
            return
        self._msg_id += 1
        self.core.region["setpoint"].write(pack_setpoint(v.setpoint, self.validator.feedforward, self._msg_id,
                                                         self._sp_buf))

    def _refuse(self, reason: str) -> None:
        self.supervisor._count("rejected")
        self.supervisor.last_reason = reason
        self._reject(reason)

    def _on_trajectory(self, msg: MultiDOFJointTrajectory, info: dict) -> None:
        received = time.time()
        try:
            stamp_ns, frame, offs, poses, twists, accels = spm.parse_trajectory(msg)
        except ValueError as exc:
            self._refuse(str(exc))
            return
        bad_quat = spm.quaternion_problem([pt.transforms[0].rotation for pt in msg.points])
        if bad_quat:
            self._refuse(bad_quat)
            return
        stamp = stamp_ns * 1e-9
        self._submit(Setpoint(stamp, frame, stamp + np.asarray(offs, dtype=float), np.asarray(poses, dtype=float),
                              np.asarray(twists, dtype=float), np.asarray(accels, dtype=float), received,
                              "trajectory", published=info["source_timestamp"] * 1e-9))

    def _on_pose(self, msg: PoseStamped, info: dict) -> None:
        received = time.time()
        bad_quat = spm.quaternion_problem([msg.pose.orientation])
        if bad_quat:
            self._refuse(bad_quat)
            return
        stamp = spm.stamp_to_ns(msg.header.stamp) * 1e-9
        pose = np.asarray(spm.pose_stamped_to_pose(msg), dtype=float)
        twist, accel = self._pose_diff(stamp, pose)
        self._submit(Setpoint(stamp, msg.header.frame_id, np.array([stamp]), pose[None, :], twist[None, :],
                              accel[None, :], received, "pose", published=info["source_timestamp"] * 1e-9))

    def _allowed(self, namespace: str, name: str) -> bool:
        allow = self.p["setpoint_publishers"]
        full = f"{namespace.rstrip('/')}/{name}"
        return "*" in allow or name in allow or full in allow

    def _check_publishers(self) -> None:
        """Who publishes on the setpoint topics. A publisher of another message type is reported (DDS never
        matches it, so its messages cannot arrive). A node outside ``setpoint_publishers`` makes every setpoint be
        refused while it publishes: the rig stops jerk-limited and holds (default deny; see docs/faults.md)."""
        found: dict[str, str] = {}
        strangers = []
        for topic, type_name in self._setpoint_topics.items():
            for info in self.get_publishers_info_by_topic(topic):
                who = f"{info.node_namespace.rstrip('/')}/{info.node_name}"
                if info.topic_type != type_name:
                    found[who] = f"a publisher of another message type on {topic} ({info.topic_type}, node {who})"
                elif not self._allowed(info.node_namespace, info.node_name):
                    strangers.append(who)
                    found[who] = f"setpoints from {who} on {topic}: not an allowed setpoint publisher"
        for who, text in found.items():
            if self._foreign.get(who) != text:
                self._refuse(text + ": ignored")
                self.get_logger().error(text)
        self._foreign = found
        self._strangers = sorted(set(strangers))

    # -------------------------------------------------------------------- records, replies, liveness
    def _drain(self) -> None:
        core = self.core
        core.region["parent_beat"].tick()
        core.forward_logs(self.get_logger())
        for cid, ok, msg in ch.pop_replies(core.region["replies"]):
            fut = self._pending.pop(cid, (None, 0.0))[0]
            if fut is not None and not fut.done():
                fut.set_result((ok, msg))
        now = time.monotonic()
        for cid, (fut, deadline) in list(self._pending.items()):
            if now > deadline or not core.alive():
                del self._pending[cid]
                fut.set_result((False, "no answer from the real-time core"))
        rows = core.region["records"].pop()
        if rows.shape[0]:
            recs = ch.Records(rows)
            self.timing.add(recs)
            self.tracking.add_forces(recs)
            self._last_rec = recs
            self._publish_state_changes(recs)
            if self.p["cycle_topics"]:
                self._publish_cycles(recs)
        n, _ = core.region["status"].read(self._status_buf)
        if n == ch.STATUS_SIZE:
            self.status = ch.status_dict(self._status_buf)
            self._auto_step()
        if not core.alive():
            self._core_died()

    def _publish_state_changes(self, recs: ch.Records) -> None:
        """Every state the cycle went through (each record carries its cycle's state), on the latched topic."""
        codes = recs.col("state")
        changes = np.flatnonzero(np.diff(codes, prepend=-1.0 if not self._last_state else
                                         float(ch.STATE_CODE[self._last_state])))
        if changes.shape[0]:
            self._read_text_status()
        for k in changes:
            state = ch.STATES[int(codes[k])]
            reason = self.text.get("reason", "") if k == changes[-1] else ""    # the text is of the latest state
            self._last_state = state
            self.pub_ctl_state.publish(String(data=f"{state}: {reason}" if reason else state))

    def _auto_step(self) -> None:
        """auto_home / auto_arm: one command at a time once the drives are configured."""
        if not self._auto or self._pending or not self.status.get("configured"):
            return
        step = self._auto.pop(0)
        self._command(step)
        self.get_logger().info(f"auto {step} requested")

    def _core_died(self) -> None:
        now = time.monotonic()
        if self._core_dead_at is None:
            self._core_dead_at = now
            self.exit_code = EXIT_CORE_DIED
            self.get_logger().error(f"the real-time core exited with {self.core.returncode}: the drives stop on "
                                    f"SYNC / heartbeat loss")
            self._publish_diagnostics()
        elif now - self._core_dead_at > 2.0:          # the ERROR is on /diagnostics (and in the bag): stop
            raise SystemExit(EXIT_CORE_DIED)

    # -------------------------------------------------------------------- publishing
    def _joint_state(self, stamp, pos=None, vel=None, eff=None) -> JointState:
        js = JointState()
        js.header.stamp = stamp
        js.name = list(names.SLIDER_NAMES)
        js.position = [] if pos is None else [float(x) for x in pos]
        js.velocity = [] if vel is None else [float(x) for x in vel]
        js.effort = [] if eff is None else [float(x) for x in eff]
        return js

    def _publish(self) -> None:
        recs = self._last_rec
        if recs is None:
            return
        r = recs.rows[-1]
        t_ns = int(r[ch.record_index("t")] * 1e9)
        stamp = spm.ns_to_stamp(t_ns)
        lam = r[ch.record_index("lam_meas")]
        try:
            res = self.robot.fk_solve(lam, guess=self._meas_pose, tol=1e-10, max_iter=20)
            if bool(res.converged):
                self._meas_pose = res.pose
        except Exception:  # noqa: BLE001 - a bad measurement: keep the last pose
            pass
        base, platform = self.prefix + names.BASE_FRAME, self.prefix + names.PLATFORM_REFERENCE_FRAME
        self.pub_pose.publish(spm.make_pose_stamped(t_ns, base, self._meas_pose))
        self.pub_cmd.publish(spm.make_trajectory(t_ns, base, np.zeros(1), r[ch.record_index("pose_cmd")][None, :],
                                                 r[ch.record_index("twist_cmd")][None, :],
                                                 r[ch.record_index("accel_cmd")][None, :]))
        state_js = self._joint_state(stamp, lam, r[ch.record_index("lamd_meas")], r[ch.record_index("force_meas")])
        if not self.p["cycle_topics"]:
            self.pub_state.publish(state_js)
            self.pub_slider_cmd.publish(self._joint_state(stamp, r[ch.record_index("lam_cmd")],
                                                          r[ch.record_index("lamd_cmd")],
                                                          r[ch.record_index("force_ff")]))
        self.pub_joints.publish(state_js)
        self.pub_ff.publish(self._joint_state(stamp, eff=r[ch.record_index("force_ff")]))
        ref = r[ch.record_index("pose_ref_meas")]
        self.robot_state.publish(stamp, lam, self._meas_pose, ref)
        if np.all(np.isfinite(ref)):
            err = pose_error(self._meas_pose, ref)
            if recs.state() == "tracking":
                self.tracking.add_error(err)
            R_ref = rot.rpy_to_matrix(ref[3:])
            rel = np.empty(6)          # the measured TCP pose in the commanded TCP frame
            rel[:3] = R_ref.T @ (self._meas_pose[:3] - ref[:3])
            rel[3:] = rot.matrix_to_rpy(R_ref.T @ rot.rpy_to_matrix(self._meas_pose[3:]))
            self.pub_err.publish(spm.make_pose_stamped(t_ns, platform, rel))

    def _publish_cycles(self, recs: ch.Records) -> None:
        """cycle_topics: sliders/state and sliders/command of every drained cycle record, each with its cycle's
        stamp (the decimated _publish leaves these two topics out)."""
        t, lam, lamd, force = recs.col("t"), recs.vec("lam_meas"), recs.vec("lamd_meas"), recs.vec("force_meas")
        cmd, cmd_v, ff = recs.vec("lam_cmd"), recs.vec("lamd_cmd"), recs.vec("force_ff")
        for k in range(len(recs)):
            stamp = spm.ns_to_stamp(int(t[k] * 1e9))
            self.pub_state.publish(self._joint_state(stamp, lam[k], lamd[k], force[k]))
            self.pub_slider_cmd.publish(self._joint_state(stamp, cmd[k], cmd_v[k], ff[k]))

    def _publish_markers(self) -> None:
        recs = self._last_rec
        if recs is None:
            return
        lam = recs.rows[-1][ch.record_index("lam_meas")]
        self.pub_markers.publish(robot_markers(self.robot, lam, self._meas_pose, self.get_clock().now().to_msg()))

    def _read_text_status(self) -> None:
        text = ch.read_text(self.core.region["status_text"], self._text_buf)
        if text:
            try:
                self.text = json.loads(text)
            except ValueError:
                pass

    def _publish_diagnostics(self) -> None:
        self._read_text_status()
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        s, t = self.status, self.text
        arr.status = [
            diag.state_status(s, t, self.core.alive(), self.core.returncode, self.core.pid, self.cfg.feedforward),
            diag.timing_status(self.timing.summary(), self.dcfg.bus.interface, s, t, self.dt),
            diag.setpoints_status(self.supervisor.counters, self.supervisor.last_reason, t, self._strangers,
                                  time.monotonic() - self._last_reject_log < 5.0),
            diag.tracking_status(self.tracking, self.dcfg.max_force),
            *diag.drive_statuses(t)]
        self.pub_diag.publish(arr)

    # -------------------------------------------------------------------- shutdown
    def shutdown(self) -> None:
        """Ask the core to soft-park and disable the drives, wait for it (bounded), then stop it."""
        core = self.core
        if core.alive():
            try:
                self._command("shutdown")
            except RuntimeError:
                pass
            t_end = time.monotonic() + self.p["park_timeout"] + 10.0
            while core.alive() and time.monotonic() < t_end:
                core.region["parent_beat"].tick()
                core.forward_logs(self.get_logger())
                time.sleep(0.02)
        code = core.stop(5.0)
        core.forward_logs(self.get_logger())
        if code not in (0, None) and self.exit_code == 0:
            self.exit_code = EXIT_CORE_DIED
        self.get_logger().info(f"real-time core stopped (exit {code})")


def main(args: list[str] | None = None) -> int:
    return run_node(ControllerNode, args, NODE)


if __name__ == "__main__":
    sys.exit(main())
