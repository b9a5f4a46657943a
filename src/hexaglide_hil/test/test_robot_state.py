"""RobotStatePublisher (hexaglide_hil.control.robot_state) in-process with real rclpy: the latched description and
static transforms reach a late subscriber, /tf carries every moving joint of the URDF plus the reference frame, and
the robot_state node recovers the reference from tracking_error."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
tf2_msgs = pytest.importorskip("tf2_msgs.msg")
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

import rosproc  # noqa: E402
from hexaglide_hil.control import robot_state as rs  # noqa: E402
from hexaglide_kinematics import description, load_robot, names  # noqa: E402
from hexaglide_kinematics import rotations as rot  # noqa: E402


class Ctx:
    def __enter__(self):
        self.domain = rosproc.allocate_domain()
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.domain,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.nodes = []
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        return self

    def node(self, name, namespace=""):
        n = rclpy.create_node(name, namespace=namespace, context=self.ctx)
        self.nodes.append(n)
        self.ex.add_node(n)
        return n

    def add(self, n):
        self.nodes.append(n)
        self.ex.add_node(n)
        return n

    def _spin(self):
        while self.running and self.ctx.ok():
            self.ex.spin_once(timeout_sec=0.02)

    def __exit__(self, *exc):
        self.running = False
        self.thread.join(5.0)
        self.ex.shutdown(timeout_sec=1.0)
        for n in self.nodes:
            n.destroy_node()
        rclpy.shutdown(context=self.ctx)
        rosproc.release_domain(self.domain)


def _pose(robot):
    return robot.home_pose + np.array([0.05, -0.03, 0.02, 0.03, -0.02, 0.04])


def test_publisher_sends_description_static_and_moving_transforms():
    robot = load_robot()
    pose = _pose(robot)
    lam = robot.ik(pose)
    ref = pose + np.array([0.001, 0.0, -0.002, 0.0, 0.001, 0.0])
    with Ctx() as c:
        owner = c.node("controller", names.DEFAULT_NAMESPACE)
        pub = rs.RobotStatePublisher(owner, robot, max_force=900.0)
        probe = c.node("probe")
        got = {"desc": [], "static": [], "tf": []}
        probe.create_subscription(String, "/hexaglide/robot_description", got["desc"].append, rs.LATCHED)
        probe.create_subscription(TFMessage, "/tf_static", got["static"].append, rs.TF_STATIC_QOS)
        probe.create_subscription(TFMessage, "/tf", got["tf"].append, rs.TF_QOS)
        rosproc.wait_for(lambda: got["desc"] and got["static"], 20.0, message="latched topics not received")
        rosproc.wait_for(lambda: pub.pub_tf.get_subscription_count() >= 1, 20.0)
        pub.publish(123_000_000_456, lam, pose, ref)
        pub.publish(124_000_000_000, lam, np.full(6, np.nan), ref)       # a bad measurement: nothing sent
        rosproc.wait_for(lambda: got["tf"], 20.0)
        time.sleep(0.2)
    assert got["desc"][0].data == description.urdf(robot, 900.0)
    assert {t.child_frame_id for t in got["static"][0].transforms} == {
        t.child for t in description.static_transforms(robot)}
    assert len(got["tf"]) == 1
    msg = got["tf"][0]
    children = {t.child_frame_id: t for t in msg.transforms}
    expect = {t.child for t in description.moving_transforms(robot, lam, pose)} | {names.PLATFORM_REFERENCE_FRAME}
    assert set(children) == expect
    st = children[names.PLATFORM_FRAME].header.stamp
    assert (st.sec, st.nanosec) == (123, 456)
    r = children[names.PLATFORM_REFERENCE_FRAME].transform.translation
    np.testing.assert_allclose([r.x, r.y, r.z], ref[:3], atol=1e-12)


def test_robot_state_node_drives_tf_from_joint_states_and_tracking_error():
    robot = load_robot()
    pose = _pose(robot)
    ref = pose + np.array([0.002, -0.001, 0.003, 0.01, -0.02, 0.015])
    R_r = rot.rpy_to_matrix(ref[3:])
    err = np.concatenate([R_r.T @ (pose[:3] - ref[:3]),
                          rot.matrix_to_rpy(R_r.T @ rot.rpy_to_matrix(pose[3:]))])
    with Ctx() as c:
        c.add(rs.RobotStateNode(context=c.ctx))
        probe = c.node("probe")
        tfs = []
        probe.create_subscription(TFMessage, "/tf", tfs.append, rs.TF_QOS)
        pub_js = probe.create_publisher(JointState, "/hexaglide/joint_states", 10)
        pub_err = probe.create_publisher(PoseStamped, "/hexaglide/tracking_error", 10)
        rosproc.wait_for(lambda: pub_js.get_subscription_count() and pub_err.get_subscription_count(), 20.0)
        e = PoseStamped()
        e.header.frame_id = names.PLATFORM_REFERENCE_FRAME
        e.pose.position.x, e.pose.position.y, e.pose.position.z = (float(v) for v in err[:3])
        q = rot.rpy_to_quat(err[3:])
        e.pose.orientation.x, e.pose.orientation.y, e.pose.orientation.z, e.pose.orientation.w = (float(v) for v in q)
        pub_err.publish(e)
        time.sleep(0.3)
        js = JointState(name=list(names.SLIDER_NAMES), position=[float(v) for v in robot.ik(pose)])
        js.header.stamp.sec = 5
        pub_js.publish(js)
        rosproc.wait_for(lambda: tfs, 20.0)
    by = {t.child_frame_id: t.transform for t in tfs[0].transforms}
    p = by[names.PLATFORM_FRAME].translation
    np.testing.assert_allclose([p.x, p.y, p.z], pose[:3], atol=1e-8)
    r = by[names.PLATFORM_REFERENCE_FRAME]
    np.testing.assert_allclose([r.translation.x, r.translation.y, r.translation.z], ref[:3], atol=1e-8)
    q = [r.rotation.x, r.rotation.y, r.rotation.z, r.rotation.w]
    np.testing.assert_allclose(rot.quat_to_rpy(np.array(q)), ref[3:], atol=1e-8)

