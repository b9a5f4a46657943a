"""The robot's state for TF-based tools (RViz, Foxglove): robot_description, /tf_static and /tf of every link.

:class:`RobotStatePublisher` does what robot_state_publisher does for a serial robot, for the Hexaglide's closed
chain: the controller knows the measured sliders AND their FK, so it sends the pose of every link itself
(hexaglide_kinematics.description: rails and payload on /tf_static, sliders, legs and the platform on /tf) plus
the delay-aligned commanded TCP pose as ``hexaglide_platform_reference``, the frame ``tracking_error`` is
expressed in. ``robot_description`` (std_msgs/String, latched) is relative to the node's namespace; /tf and
/tf_static are absolute, as tf2 expects, and every frame carries ``frame_prefix``.

The ``robot_state`` executable wraps the class in a node for recordings without TF (sessions recorded before the
controller sent it): it subscribes ``joint_states`` (the measured sliders), solves the FK and, when
``tracking_error`` is recorded, recovers the reference frame from it. A live controller that publishes TF needs
no such node (two publishers of one frame would fight).
"""
from __future__ import annotations

import sys
from typing import Any, Iterable

import numpy as np

from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TransformStamped
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from hexaglide_kinematics import description, load_robot, names
from hexaglide_kinematics import rotations as rot
from hexaglide_kinematics.ros_node import Param, declare_params, reject_unless, run_node

#: robot_description: latched like robot_state_publisher's (transient local, reliable, depth 1)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     history=HistoryPolicy.KEEP_LAST)
#: tf2_ros' DynamicBroadcasterQoS / StaticBroadcasterQoS
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
TF_STATIC_QOS = LATCHED


def _stamp(stamp: Any) -> Time:
    """A builtin_interfaces/Time from a Time message or integer nanoseconds."""
    if isinstance(stamp, Time):
        return stamp
    sec, nsec = divmod(int(stamp), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def _msg(t: description.Transform, stamp: Time) -> TransformStamped:
    m = TransformStamped()
    m.header.stamp = stamp
    m.header.frame_id = t.parent
    m.child_frame_id = t.child
    m.transform.translation.x, m.transform.translation.y, m.transform.translation.z = (float(v) for v in
                                                                                         t.translation)
    q = m.transform.rotation
    q.x, q.y, q.z, q.w = (float(v) for v in t.rotation)
    return m


class RobotStatePublisher:
    """Publishes the description (latched) and static transforms at construction, then the moving links on every
    :meth:`publish`."""

    def __init__(self, node: Node, robot: Any, frame_prefix: str = "",
                 max_force: float | Iterable[float] = 0.0) -> None:
        self.robot = robot
        self.prefix = frame_prefix
        self.urdf = description.urdf(robot, max_force)
        self.pub_description = node.create_publisher(String, names.ROBOT_DESCRIPTION, LATCHED)
        self.pub_tf = node.create_publisher(TFMessage, names.TF, TF_QOS)
        self.pub_tf_static = node.create_publisher(TFMessage, names.TF_STATIC, TF_STATIC_QOS)
        self.pub_description.publish(String(data=self.urdf))
        now = node.get_clock().now().to_msg()
        self.pub_tf_static.publish(TFMessage(transforms=[_msg(t, now) for t in
                                                         description.static_transforms(robot, frame_prefix)]))
        self.published = 0

    def transforms(self, stamp: Any, lam_measured: np.ndarray, pose_measured: np.ndarray,
                   pose_reference: np.ndarray | None = None) -> TFMessage:
        """The /tf message of one instant (see :meth:`publish`)."""
        st = _stamp(stamp)
        tfs = description.moving_transforms(self.robot, lam_measured, pose_measured, self.prefix)
        if pose_reference is not None and np.all(np.isfinite(pose_reference)):
            tfs.append(description.pose_transform(pose_reference, names.PLATFORM_REFERENCE_FRAME, self.prefix))
        return TFMessage(transforms=[_msg(t, st) for t in tfs])

    def publish(self, stamp: Any, lam_measured: np.ndarray, pose_measured: np.ndarray,
                pose_reference: np.ndarray | None = None) -> None:
        """base -> platform (``pose_measured``, the FK of ``lam_measured``), rail -> slider and slider -> leg of
        every chain, and base -> ``hexaglide_platform_reference`` when ``pose_reference`` is finite; ``stamp`` is a
        builtin_interfaces/Time or integer nanoseconds (the measurement's time)."""
        if not (np.all(np.isfinite(lam_measured)) and np.all(np.isfinite(pose_measured))):
            return
        self.pub_tf.publish(self.transforms(stamp, lam_measured, pose_measured, pose_reference))
        self.published += 1


# -------------------------------------------------------------------------------------------------------------
# robot_state: the class as a node, for recordings without TF
# -------------------------------------------------------------------------------------------------------------
NODE = "robot_state"
PARAMS = (
    Param("robot_config", "", "robot model ('' = config/hexaglide.yaml)"),
    Param("frame_prefix", "", "prefix of every TF frame (two rigs on one DDS domain)"),
    Param("joint_states", names.JOINT_STATES, "measured sliders (sensor_msgs/JointState slider_1..6)"),
    Param("tracking_error", names.TRACKING_ERROR,
          "measured TCP pose in the reference frame (PoseStamped); '' = no reference frame"),
    Param("max_rate", 50.0, "[Hz] at most this many /tf messages per second", (0.1, 1000.0)),
)


class RobotStateNode(Node):
    """joint_states -> FK -> :class:`RobotStatePublisher` (the reference from tracking_error when present)."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__(NODE, namespace=names.DEFAULT_NAMESPACE, **node_kwargs)
        self.p = declare_params(self, PARAMS)
        robot = load_robot(self.p["robot_config"] or None)
        self.state = RobotStatePublisher(self, robot, self.p["frame_prefix"])
        self.robot = robot
        self._pose = np.asarray(robot.home_pose, dtype=float).copy()
        self._err: np.ndarray | None = None
        self._last_ns = -10**18
        self._min_dt_ns = int(1e9 / self.p["max_rate"])
        self.create_subscription(JointState, self.p["joint_states"], self._on_joints, 50)
        if self.p["tracking_error"]:
            self.create_subscription(PoseStamped, self.p["tracking_error"], self._on_error, 50)
        reject_unless(self, {})
        self.get_logger().info(f"robot_state: {self.p['joint_states']} -> /tf ({len(description.frames(robot))} "
                               f"frames), {names.ROBOT_DESCRIPTION} latched")

    def _on_error(self, msg: PoseStamped) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        self._err = np.array([p.x, p.y, p.z, *rot.quat_to_rpy(np.array([q.x, q.y, q.z, q.w]))])

    def _reference(self) -> np.ndarray | None:
        """ref such that measured = ref * err (tracking_error is the measured pose in the reference frame)."""
        if self._err is None:
            return None
        R_m, R_e = rot.rpy_to_matrix(self._pose[3:]), rot.rpy_to_matrix(self._err[3:])
        R_r = R_m @ R_e.T
        return np.concatenate([self._pose[:3] - R_r @ self._err[:3], rot.matrix_to_rpy(R_r)])

    def _on_joints(self, msg: JointState) -> None:
        t_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if t_ns - self._last_ns < self._min_dt_ns and t_ns >= self._last_ns:
            return
        lam = np.full(6, np.nan)
        for name, pos in zip(msg.name, msg.position):
            if name in names.SLIDER_NAMES:
                lam[names.SLIDER_NAMES.index(name)] = pos
        if not np.all(np.isfinite(lam)):
            return
        res = self.robot.fk_solve(lam, guess=self._pose, tol=1e-10, max_iter=20)
        if not bool(res.converged):
            return
        self._pose = np.asarray(res.pose, dtype=float)
        self._last_ns = t_ns
        self.state.publish(msg.header.stamp, lam, self._pose, self._reference())


def main(args: list[str] | None = None) -> int:
    return run_node(RobotStateNode, args, NODE)


if __name__ == "__main__":
    sys.exit(main())
