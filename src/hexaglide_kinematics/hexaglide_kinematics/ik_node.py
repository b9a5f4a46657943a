"""``ik_solver``: a thin node mapping TCP pose setpoints to slider positions (inverse kinematics, eq. 2.4-2.8).

In the namespace ``/hexaglide`` (relative names): subscribes ``setpoint/pose`` (geometry_msgs/PoseStamped, frame
``hexaglide_base``), publishes ``ik/joint_states`` (sensor_msgs/JointState, ``slider_1``..``slider_6`` positions
[m], stamp of the setpoint). A pose that violates a limit (``robot.check``: stroke, reach, passive joints, leg
clearance, conditioning), a non-finite pose, a zero quaternion or a wrong frame gives the ERROR status
``ik_solver: setpoints`` on ``/diagnostics`` (naming the limit and the excess; a rejection is logged, not kept as a
key) and NO joint state: never a NaN or an out-of-limit one. The status is also published every
``diagnostic_period``; it returns to OK with the next pose solved.

Parameters: :data:`PARAMS` (``ik_solver --help``), all read-only. Embedded demo: with the defaults it logs the IK
of the home pose at startup and then solves every setpoint it receives.
"""
from __future__ import annotations

import math
import sys
import time
from typing import Any, Sequence

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from . import names
from . import rotations as rot
from .robot import load_robot
from .ros_node import Param, declare_params, reject_unless, run_node

NODE = "ik_solver"
POSE_TOPIC = names.SETPOINT_POSE
JOINT_TOPIC = "ik/joint_states"
DIAG_NAME = f"{NODE}: setpoints"
HARDWARE_ID = "hexaglide"           # the robot model, not a device: stable across runs
_DIAG_MIN_INTERVAL = 0.1  # [s] error diagnostics are throttled to 10 Hz (a new kind of error is sent at once)
PARAMS = (
    Param("robot_config", "", "robot model: path or config name ('' = config/hexaglide.yaml)"),
    Param("frame_id", names.BASE_FRAME, "setpoints in any other frame are rejected; frame of the joint states"),
    Param("diagnostic_period", 1.0, "[s] period of the ik_solver: setpoints status (0 = only on changes)",
          (0.0, 3600.0)),
)


def pose_from_msg(msg: PoseStamped) -> np.ndarray:
    """(6,) x, y, z, roll, pitch, yaw of a PoseStamped; ValueError for a non-finite or zero quaternion."""
    p, q = msg.pose.position, msg.pose.orientation
    quat = np.array([q.x, q.y, q.z, q.w], dtype=float)
    xyz = np.array([p.x, p.y, p.z], dtype=float)
    if not (np.all(np.isfinite(quat)) and np.all(np.isfinite(xyz))):
        raise ValueError(f"non-finite pose: position {xyz.tolist()}, quaternion {quat.tolist()}")
    norm = float(np.linalg.norm(quat))
    if norm < 1e-6:
        raise ValueError(f"quaternion has norm {norm:.3g}: not a rotation")
    return np.concatenate([xyz, rot.quat_to_rpy(quat / norm)])


class IkNode(Node):
    """Pose setpoint -> slider positions, with limit diagnostics."""

    def __init__(self, **node_kwargs: Any) -> None:
        node_kwargs.setdefault("namespace", names.DEFAULT_NAMESPACE)
        super().__init__(NODE, **node_kwargs)
        p = declare_params(self, PARAMS)
        cfg, self.frame_id, period = p["robot_config"], p["frame_id"], p["diagnostic_period"]
        reject_unless(self, {})
        self.robot = load_robot(cfg or None)
        self.names = [f"slider_{i + 1}" for i in range(self.robot.n)]
        self.pub_joints = self.create_publisher(JointState, JOINT_TOPIC, 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.sub = self.create_subscription(PoseStamped, POSE_TOPIC, self.on_pose, 10)
        self.n_solved = 0
        self.n_rejected = 0
        self.last_error: tuple[str, list[KeyValue]] | None = None
        self._last_diag_t = -math.inf
        self._last_diag_msg = ""
        if period > 0.0:
            self.create_timer(period, self.publish_status)
        home = np.asarray(self.robot.home_pose, dtype=float)
        self.get_logger().info(
            f"ik_solver ready ({cfg or 'config/hexaglide.yaml'}): {POSE_TOPIC} -> {JOINT_TOPIC}; home pose "
            f"{np.round(home, 4).tolist()} -> lambda {np.round(self.robot.ik(home), 6).tolist()} m")

    # ------------------------------------------------------------------ callbacks
    def on_pose(self, msg: PoseStamped) -> None:
        if msg.header.frame_id and msg.header.frame_id != self.frame_id:
            self.reject(f"pose frame '{msg.header.frame_id}' is not '{self.frame_id}'", [])
            return
        try:
            pose = pose_from_msg(msg)
        except ValueError as exc:
            self.reject(str(exc), [])
            return
        report = self.robot.check(pose)
        lam = self.robot.ik(pose)
        if not report.ok or not np.all(np.isfinite(lam)):
            values = [KeyValue(key=f"{v.name} {v.chain}".strip(), value=f"exceeded by {v.excess:.6g} {v.unit}")
                      for v in report.violations]
            if not np.all(np.isfinite(lam)):
                values.append(KeyValue(key="reach", value="a leg cannot reach this pose (IK has no solution)"))
            self.reject(f"pose violates limits: {report.summary()}", values, pose)
            return
        out = JointState()
        out.header.stamp = msg.header.stamp if (msg.header.stamp.sec or msg.header.stamp.nanosec) \
            else self.get_clock().now().to_msg()
        out.header.frame_id = self.frame_id
        out.name = list(self.names)
        out.position = [float(x) for x in lam]
        self.pub_joints.publish(out)
        self.n_solved += 1
        if self.last_error is not None:
            self.last_error = None
            self.publish_status()

    def reject(self, message: str, values: Sequence[KeyValue], pose: np.ndarray | None = None) -> None:
        self.n_rejected += 1
        vals = list(values)
        if pose is not None:
            vals.append(KeyValue(key="pose [x y z roll pitch yaw]", value=" ".join(f"{x:.6g}" for x in pose)))
        self.last_error = (message, vals)
        now = time.monotonic()
        if message != self._last_diag_msg or now - self._last_diag_t >= _DIAG_MIN_INTERVAL:
            self._last_diag_t, self._last_diag_msg = now, message
            self.get_logger().warning(f"setpoint rejected, no joint state published: {message}",
                                      throttle_duration_sec=1.0)
            self.publish_status()

    def publish_status(self) -> None:
        st = DiagnosticStatus(name=DIAG_NAME, hardware_id=HARDWARE_ID)
        counters = [KeyValue(key="solved", value=str(self.n_solved)),
                    KeyValue(key="rejected", value=str(self.n_rejected))]
        if self.last_error is None:
            st.level, st.message = DiagnosticStatus.OK, "solving pose setpoints"
            st.values = counters
        else:
            st.level, st.message = DiagnosticStatus.ERROR, self.last_error[0]
            st.values = list(self.last_error[1]) + counters
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [st]
        self.pub_diag.publish(arr)


def main(args: list[str] | None = None) -> int:
    return run_node(IkNode, args, NODE)


if __name__ == "__main__":
    sys.exit(main())
