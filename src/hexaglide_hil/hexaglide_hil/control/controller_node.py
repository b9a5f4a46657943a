"""``controller`` node: the HIL motion controller embedding the CANopen master (hexaglide_drivers.master).

The cycle (:meth:`hexaglide_hil.control.controller.Controller.cycle`) runs inside ``DriveMaster.run`` on its own thread,
timed by the SYNC period; this node only

- converts setpoint messages and swaps them into the controller's latest-setpoint buffer
  (``/hexaglide/setpoint/trajectory`` MultiDOFJointTrajectory, ``/hexaglide/setpoint/pose`` PoseStamped),
- drains the controller's decimated record queue from a timer and publishes
  ``/hexaglide/platform/pose`` (PoseStamped, FK of the measured sliders), ``/hexaglide/platform/command``
  (MultiDOFJointTrajectory, 1 point: commanded pose/twist/accel), ``/hexaglide/sliders/state``,
  ``/hexaglide/sliders/command``, ``/hexaglide/sliders/feedforward`` (JointState), ``/hexaglide/tracking_error``
  (TwistStamped: linear = position error [m], angular = rotation-vector error [rad], measured - commanded),
  ``/diagnostics`` (controller state, 'hexaglide/controller/timing', supervisor, drives) and
  ``/hexaglide/markers`` (MarkerArray),
- offers std_srvs/Trigger services ``/hexaglide/controller/{home,arm,disarm,estop,recover}`` and the e-stop topic
  ``/hexaglide/estop`` (std_msgs/Bool, true = quick stop of all drives),
- soft-parks the robot on shutdown (SIGINT/SIGTERM) before disabling the drives.
"""
from __future__ import annotations

import signal
import sys
import threading
import time
from typing import Any

import numpy as np

import rclpy
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from hexaglide_kinematics import load_robot
from hexaglide_kinematics import rotations as rot
from hexaglide_kinematics.configio import ConfigError, load_yaml

from .. import setpoint_msgs as spm
from .controller import (ESTOP, FAULT, MOVING_STATES, PARKED, Controller, ControllerConfig, PoseDifferentiator)
from .markers import robot_markers
from .supervisor import Setpoint

NODE_PARAMS_DEFAULTS = {
    "drive_config": "drives.yaml", "publish_rate": 50.0, "marker_rate": 10.0, "diagnostics_rate": 2.0,
    "auto_home": False, "auto_arm": False, "boot_retry_period": 1.0, "park_timeout": 15.0,
    # drive bus overrides (the bring-up and the tests point the master at their own hub)
    "bus_interface": "", "bus_channel": "", "bus_port": 0,
    # YAML mapping deep-merged over drives.yaml, e.g. "{cycle: {period: 0.01}}" (same as mock_drives' overrides)
    "drive_overrides": "",
}


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _unflatten(flat: dict) -> dict:
    out: dict = {}
    for k, v in flat.items():
        cur = out
        parts = k.split(".")
        for p in parts[:-1]:
            cur = cur.setdefault(p, {})
        cur[parts[-1]] = v
    return out


def _declare_value(v: Any) -> Any:
    if isinstance(v, (list, tuple)):
        return Parameter.Type.DOUBLE_ARRAY if len(v) == 0 else [float(x) for x in v]
    return v


class ControllerNode(Node):
    """Thin ROS adapter around :class:`Controller` + ``DriveMaster``."""

    def __init__(self) -> None:
        super().__init__("controller")
        data, path = load_yaml("controller.yaml")
        params = dict(data.get("controller", {}).get("ros__parameters", {}))
        flat = {**NODE_PARAMS_DEFAULTS, **_flatten(params)}
        for k, v in flat.items():
            dv = _declare_value(v)
            if dv is Parameter.Type.DOUBLE_ARRAY:
                self.declare_parameter(k, Parameter.Type.DOUBLE_ARRAY)
            else:
                self.declare_parameter(k, dv)
        values = {}
        from rclpy.exceptions import ParameterUninitializedException
        for k in flat:
            try:
                p = self.get_parameter(k)
                values[k] = [] if p.type_ == Parameter.Type.NOT_SET else p.value
            except ParameterUninitializedException:      # an empty list in the YAML (typed, no value)
                values[k] = []
            if isinstance(values[k], (tuple,)) or type(values[k]).__name__ == "array":
                values[k] = list(values[k])
        node_keys = set(NODE_PARAMS_DEFAULTS) | {"drive_config"}
        ctl_params = _unflatten({k: v for k, v in values.items() if k not in node_keys})
        self.cfg = ControllerConfig.from_dict(ctl_params, path.name)
        self.p = {k: values[k] for k in node_keys}

        self.robot = load_robot(self.cfg.robot_config, payload=self.cfg.include_payload)
        from hexaglide_drivers.config import load_drive_config, parse_overrides
        from hexaglide_drivers.master import DriveMaster
        overrides: dict = parse_overrides(str(self.p["drive_overrides"]))
        bus = {}
        if self.p["bus_interface"]:
            bus["interface"] = self.p["bus_interface"]
        if self.p["bus_channel"]:
            bus["channel"] = self.p["bus_channel"]
        if int(self.p["bus_port"]):
            bus["port"] = int(self.p["bus_port"])
        if bus:
            overrides["bus"] = {**overrides.get("bus", {}), **bus}
        self.dcfg = load_drive_config(self.p["drive_config"], overrides=overrides or None)
        self.max_force = np.asarray(getattr(self.dcfg, "max_force", np.full(6, np.inf)), dtype=float)
        self.ctl = Controller(self.robot, self.cfg, float(self.dcfg.cycle_period), clock=time.time)
        self.master = DriveMaster(self.dcfg)
        self._stop = threading.Event()
        self._cycle_stop = threading.Event()
        self._home_lock = threading.Lock()
        self._configured = threading.Event()
        self._run_thread: threading.Thread | None = None
        self._boot_error = ""
        self._pose_diff = PoseDifferentiator()
        self._meas_pose = np.asarray(self.robot.home_pose, dtype=float).copy()
        self._last_record = None
        self._peak_force = np.zeros(6)
        self._err_sq = np.zeros(6)
        self._err_max = np.zeros(6)
        self._err_n = 0
        self._names = [f"slider_{i + 1}" for i in range(6)]

        sub_group = MutuallyExclusiveCallbackGroup()
        srv_group = ReentrantCallbackGroup()
        self.create_subscription(MultiDOFJointTrajectory, spm.TRAJECTORY_TOPIC, self._on_trajectory, 10,
                                 callback_group=sub_group)
        self.create_subscription(PoseStamped, spm.POSE_TOPIC, self._on_pose, 10, callback_group=sub_group)
        self.create_subscription(Bool, "/hexaglide/estop", self._on_estop_topic, 10, callback_group=srv_group)
        for name, cb in (("home", self._srv_home), ("arm", self._srv_arm), ("disarm", self._srv_disarm),
                         ("estop", self._srv_estop), ("recover", self._srv_recover)):
            self.create_service(Trigger, f"/hexaglide/controller/{name}", cb, callback_group=srv_group)
        self.pub_pose = self.create_publisher(PoseStamped, "/hexaglide/platform/pose", 10)
        self.pub_cmd = self.create_publisher(MultiDOFJointTrajectory, "/hexaglide/platform/command", 10)
        self.pub_state = self.create_publisher(JointState, "/hexaglide/sliders/state", 10)
        self.pub_slider_cmd = self.create_publisher(JointState, "/hexaglide/sliders/command", 10)
        self.pub_ff = self.create_publisher(JointState, "/hexaglide/sliders/feedforward", 10)
        self.pub_err = self.create_publisher(TwistStamped, "/hexaglide/tracking_error", 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.pub_markers = self.create_publisher(MarkerArray, "/hexaglide/markers", 1)
        pub_group = MutuallyExclusiveCallbackGroup()
        self.create_timer(1.0 / float(self.p["publish_rate"]), self._publish, callback_group=pub_group)
        self.create_timer(1.0 / float(self.p["marker_rate"]), self._publish_markers, callback_group=pub_group)
        self.create_timer(1.0 / float(self.p["diagnostics_rate"]), self._publish_diagnostics,
                          callback_group=pub_group)
        self.add_on_set_parameters_callback(self._on_params)
        self._boot_thread = threading.Thread(target=self._boot, name="drive_boot", daemon=True)
        self._boot_thread.start()
        self.get_logger().info(
            f"controller: {self.cfg.feedforward} feedforward, cycle {self.dcfg.cycle_period * 1e3:.1f} ms, "
            f"bus {getattr(self.dcfg.bus, 'describe', lambda: '')()}")

    # -------------------------------------------------------------------- drives
    def _boot(self) -> None:
        """Configure the drives (retrying until they answer), home when allowed, start the SYNC-timed cycle."""
        while not self._stop.is_set():
            try:
                self.master.configure()
                break
            except Exception as exc:  # noqa: BLE001 - reported, retried
                self._boot_error = f"drive boot failed: {exc}"
                self.get_logger().warn(self._boot_error + f" (retry in {self.p['boot_retry_period']} s)")
                self._stop.wait(float(self.p["boot_retry_period"]))
        if self._stop.is_set():
            return
        self._boot_error = ""
        self._configured.set()
        # absolute encoders home without motion; drive homing (motion) only on request or auto_home
        if self.dcfg.homing.method == "absolute" or self.p["auto_home"]:
            try:
                self.master.home()
            except Exception as exc:  # noqa: BLE001
                self._boot_error = f"homing failed: {exc}"
                self.get_logger().error(self._boot_error)
        self._start_cycle()
        self.get_logger().info(f"drives configured (homed: {self.master.homed}); control cycle running")
        if self.p["auto_arm"] and self.master.homed:
            ok, msg = self._do_arm()
            self.get_logger().info(f"auto arm: {msg}")

    def _start_cycle(self) -> None:
        self._cycle_stop = threading.Event()
        self._run_thread = threading.Thread(target=self._run, name="control_cycle", daemon=True)
        self._run_thread.start()
        self._wait_feedback(lambda fb: True, 2.0)

    def _stop_cycle(self) -> None:
        self._cycle_stop.set()
        if self._run_thread is not None:
            self._run_thread.join(timeout=5.0)

    def _run(self) -> None:
        try:
            self.master.run(self.ctl.cycle, self._cycle_stop)
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"control cycle stopped: {exc}")
            self.ctl.events.append((time.time(), f"control cycle stopped: {exc}"))

    def _wait_feedback(self, pred, timeout: float) -> bool:
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            fb = self.ctl.last_feedback
            if fb is not None and pred(fb):
                return True
            time.sleep(0.01)
        return False

    def _do_home(self) -> tuple[bool, str]:
        """Home per drives.yaml; the master homes with the cycle stopped (drives not enabled)."""
        if not self._configured.is_set():
            return False, self._boot_error or "drives not configured yet"
        if self.master.homed:
            return True, "homed"
        if self.ctl.state not in ("disarmed", "fault", "estop"):
            return False, f"cannot home while {self.ctl.state}: disarm first"
        with self._home_lock:
            self._stop_cycle()
            try:
                self.master.home()
            except Exception as exc:  # noqa: BLE001
                return False, f"homing failed: {exc}"
            finally:
                self._start_cycle()
        return (True, "homed") if self.master.homed else (False, "homing did not complete")

    def _do_arm(self) -> tuple[bool, str]:
        if not self._configured.is_set():
            return False, self._boot_error or "drives not configured yet"
        fb = self.ctl.last_feedback
        if fb is None or not fb.homed:
            return False, "not homed: call /hexaglide/controller/home first"
        if not fb.all_enabled:
            try:
                self.master.enable()
            except Exception as exc:  # noqa: BLE001
                return False, f"enable failed: {type(exc).__name__}: {exc}"
            if not self._wait_feedback(lambda f: bool(f.all_enabled), 5.0):
                return False, "drives did not reach Operation Enabled"
        return self.ctl.arm()

    # -------------------------------------------------------------------- services / topics
    def _srv_home(self, req, resp):
        resp.success, resp.message = self._do_home()
        return resp

    def _srv_arm(self, req, resp):
        resp.success, resp.message = self._do_arm()
        return resp

    def _srv_disarm(self, req, resp):
        resp.success, resp.message = self.ctl.disarm()
        return resp

    def _estop(self, why: str) -> None:
        self.ctl.estop()
        try:
            self.master.halt()
        except Exception as exc:  # noqa: BLE001
            self.get_logger().error(f"halt failed: {exc}")
        self.get_logger().warn(f"E-STOP: {why}")

    def _srv_estop(self, req, resp):
        self._estop("service call")
        resp.success, resp.message = True, "quick stop of all drives"
        return resp

    def _on_estop_topic(self, msg: Bool) -> None:
        if msg.data:
            self._estop("/hexaglide/estop")

    def _srv_recover(self, req, resp):
        try:
            self.master.recover()
        except Exception as exc:  # noqa: BLE001
            resp.success, resp.message = False, f"recover failed: {type(exc).__name__}: {exc}"
            return resp
        self.ctl.recover()
        resp.success, resp.message = True, "recovered: arm again"
        return resp

    def _on_params(self, params):
        from rcl_interfaces.msg import SetParametersResult
        for p in params:
            if p.name == "feedforward":
                try:
                    self.ctl.set_feedforward(p.value)
                except ValueError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _on_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        try:
            stamp_ns, frame, offs, poses, twists, accels = spm.parse_trajectory(msg)
        except ValueError as exc:
            self.ctl.events.append((time.time(), f"setpoint rejected: {exc}"))
            self.ctl.supervisor.counters["rejected"] = self.ctl.supervisor.counters.get("rejected", 0) + 1
            return
        stamp = stamp_ns * 1e-9
        sp = Setpoint(stamp, frame, stamp + np.asarray(offs, dtype=float), np.asarray(poses, dtype=float),
                      np.asarray(twists, dtype=float), np.asarray(accels, dtype=float), time.time(), "trajectory")
        self.ctl.submit(sp)

    def _on_pose(self, msg: PoseStamped) -> None:
        stamp = spm.stamp_to_ns(msg.header.stamp) * 1e-9
        pose = np.asarray(spm.pose_stamped_to_pose(msg), dtype=float)
        twist, accel = self._pose_diff(stamp, pose)
        sp = Setpoint(stamp, msg.header.frame_id, np.array([stamp]), pose[None, :], twist[None, :], accel[None, :],
                      time.time(), "pose")
        self.ctl.submit(sp)

    # -------------------------------------------------------------------- publishing (never in the cycle)
    def _joint_state(self, stamp, pos=None, vel=None, eff=None) -> JointState:
        js = JointState()
        js.header.stamp = stamp
        js.name = list(self._names)
        js.position = [] if pos is None else [float(x) for x in pos]
        js.velocity = [] if vel is None else [float(x) for x in vel]
        js.effort = [] if eff is None else [float(x) for x in eff]
        return js

    def _publish(self) -> None:
        recs = []
        q = self.ctl.records
        while q:
            try:
                recs.append(q.popleft())
            except IndexError:
                break
        if not recs:
            return
        for r in recs:
            self._peak_force = np.maximum(self._peak_force, np.abs(r.force_meas))
        r = recs[-1]
        self._last_record = r
        stamp = spm.ns_to_stamp(int(r.t * 1e9))
        # measured platform pose: FK of the measured sliders, warm-started from the last one
        try:
            res = self.robot.fk_solve(r.lam_meas, guess=self._meas_pose, tol=1e-10, max_iter=20)
            if bool(res.converged):
                self._meas_pose = res.pose
        except Exception:  # noqa: BLE001
            pass
        ps = spm.make_pose_stamped(int(r.t * 1e9), spm.BASE_FRAME, self._meas_pose) \
            if hasattr(spm, "make_pose_stamped") else None
        if ps is not None:
            self.pub_pose.publish(ps)
        self.pub_cmd.publish(spm.make_trajectory(int(r.t * 1e9), spm.BASE_FRAME, np.zeros(1), r.pose_cmd[None, :],
                                                 r.twist_cmd[None, :], r.accel_cmd[None, :]))
        self.pub_state.publish(self._joint_state(stamp, r.lam_meas, r.lamd_meas, r.force_meas))
        self.pub_slider_cmd.publish(self._joint_state(stamp, r.lam_cmd, r.lamd_cmd, r.force_ff))
        self.pub_ff.publish(self._joint_state(stamp, eff=r.force_ff))
        if r.pose_ref_meas is not None:
            err = self._meas_pose.copy()
            err[:3] = self._meas_pose[:3] - r.pose_ref_meas[:3]
            Rm = rot.rpy_to_matrix(self._meas_pose[3:])
            Rr = rot.rpy_to_matrix(r.pose_ref_meas[3:])
            err[3:] = rot.matrix_to_rotvec(Rm @ Rr.T)
            ts = TwistStamped()
            ts.header.stamp = stamp
            ts.header.frame_id = r.state            # the controller state the error was measured in
            ts.twist.linear.x, ts.twist.linear.y, ts.twist.linear.z = (float(x) for x in err[:3])
            ts.twist.angular.x, ts.twist.angular.y, ts.twist.angular.z = (float(x) for x in err[3:])
            self.pub_err.publish(ts)

    def _publish_markers(self) -> None:
        r = self._last_record
        if r is None:
            return
        self.pub_markers.publish(robot_markers(self.robot, r.lam_meas, self._meas_pose,
                                               self.get_clock().now().to_msg()))

    def _publish_diagnostics(self) -> None:
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        ctl = self.ctl
        st = DiagnosticStatus(name="hexaglide/controller", hardware_id="hexaglide")
        if ctl.state in (ESTOP, FAULT) or self._boot_error:
            st.level = DiagnosticStatus.ERROR
        elif ctl.state in ("stopping", "holding"):
            st.level = DiagnosticStatus.WARN
        else:
            st.level = DiagnosticStatus.OK
        st.message = f"{ctl.state}: {self._boot_error or ctl.reason}"
        kv = {"state": ctl.state, "reason": ctl.reason, "feedforward": ctl.feedforward,
              "homed": ctl.homed, "enabled": ctl.enabled, "command_backstop_hits": ctl.violations,
              "trajectory_fallbacks": ctl.gen.failures}
        kv.update({f"setpoints_{k}": v for k, v in ctl.supervisor.counters.items()})
        kv["last_rejection"] = ctl.supervisor.last_reason
        kv.update({f"peak_force_{n}": f"{f:.1f}" for n, f in zip(self._names, self._peak_force)})
        kv.update({f"max_force_{n}": f"{f:.1f}" for n, f in zip(self._names, self.max_force)})
        st.values = [KeyValue(key=k, value=str(v)) for k, v in kv.items()]
        arr.status.append(st)
        tim = ctl.timing.summary()
        try:   # the master owns the SYNC period: its figures are the authority on deadlines and jitter
            mt = self.master.timing.stats()
            tim["cycles"] = int(mt.get("cycles", tim["cycles"]))
            tim["missed_deadlines"] = int(mt.get("missed", tim["missed_deadlines"]))
            if "jitter_ms" in mt:
                tim["period_jitter_p99_us"] = float(mt["jitter_ms"]["p99"]) * 1e3
            if "compute_ms" in mt:
                tim["cycle_io_p99_us"] = float(mt["compute_ms"]["p99"]) * 1e3
            tim["missed_fraction"] = float(mt.get("missed_fraction", 0.0))
        except Exception:  # noqa: BLE001 - master not running yet
            pass
        ts = DiagnosticStatus(name="hexaglide/controller/timing", hardware_id="hexaglide",
                              level=DiagnosticStatus.OK, message="cycle timing")
        ts.values = [KeyValue(key=k, value=(f"{v:.1f}" if isinstance(v, float) else str(v))) for k, v in tim.items()]
        arr.status.append(ts)
        events = list(ctl.events)[-5:]
        if events:
            ev = DiagnosticStatus(name="hexaglide/controller/events", hardware_id="hexaglide",
                                  level=DiagnosticStatus.OK, message=events[-1][1][:200])
            ev.values = [KeyValue(key=f"{t:.3f}", value=text[:400]) for t, text in events]
            arr.status.append(ev)
        try:
            for d in self.master.diagnostics() or []:
                s = DiagnosticStatus()
                if isinstance(d, DiagnosticStatus):
                    s = d
                else:
                    s.name = str(d.get("name", "hexaglide/drives"))
                    s.level = bytes([int(d.get("level", 0))])
                    s.message = str(d.get("message", ""))
                    s.hardware_id = str(d.get("hardware_id", "hexaglide"))
                    vals = d.get("values", {})
                    items = vals.items() if isinstance(vals, dict) else vals
                    s.values = [KeyValue(key=str(k), value=str(v)) for k, v in items]
                arr.status.append(s)
        except Exception as exc:  # noqa: BLE001
            arr.status.append(DiagnosticStatus(name="hexaglide/drives", level=DiagnosticStatus.WARN,
                                               message=f"drive diagnostics unavailable: {exc}"))
        self.pub_diag.publish(arr)

    # -------------------------------------------------------------------- shutdown
    def park_and_stop(self) -> None:
        """Soft park (jerk-limited to the park pose) if moving, then disable and close the bus, time-bounded."""
        if self._run_thread is not None and self._run_thread.is_alive():
            if self.ctl.state in MOVING_STATES or self.ctl.state in ("waiting", "holding"):
                self.ctl.park()
                t_end = time.monotonic() + float(self.p["park_timeout"])
                while time.monotonic() < t_end and self.ctl.state not in (PARKED, ESTOP, FAULT, "disarmed"):
                    time.sleep(0.02)
                if self.ctl.state != PARKED:
                    try:
                        self.master.halt("soft park did not complete")
                    except Exception:  # noqa: BLE001
                        pass
            if self.ctl.enabled:
                try:
                    self.master.disable(timeout=3.0)
                except Exception as exc:  # noqa: BLE001
                    print(f"controller: disable on shutdown: {exc}", file=sys.stderr)
        self._stop.set()
        self._stop_cycle()
        try:
            self.master.shutdown()
        except Exception:  # noqa: BLE001
            pass


def main(args: list[str] | None = None) -> None:
    sys.setswitchinterval(0.0005)     # let the cycle thread take the GIL quickly from the ROS threads
    rclpy.init(args=args)
    node = None
    try:
        node = ControllerNode()
    except ConfigError as exc:
        print(f"controller: configuration error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        sys.exit(2)
    executor = MultiThreadedExecutor(num_threads=3)
    executor.add_node(node)
    signal.signal(signal.SIGTERM, lambda *_: rclpy.try_shutdown())
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.get_logger().info("shutting down: soft park")
        node.park_and_stop()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
