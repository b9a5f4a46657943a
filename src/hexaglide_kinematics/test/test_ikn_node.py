"""ik_solver node (hexaglide_kinematics.ik_node) in-process with real rclpy: IK output, limit diagnostics, parameters."""
from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from hexaglide_kinematics import load_robot
from hexaglide_kinematics import rotations as rot

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

import rosproc  # noqa: E402
from hexaglide_kinematics.ik_node import IkNode, pose_from_msg  # noqa: E402


def pose_msg(pose, frame="hexaglide_base", quat=None, stamp=(12, 345)) -> PoseStamped:
    m = PoseStamped()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in pose[:3])
    q = rot.rpy_to_quat(np.asarray(pose[3:], dtype=float)) if quat is None else quat
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = (float(v) for v in q)
    return m


def random_poses(n: int, seed: int = 1) -> np.ndarray:
    robot = load_robot()
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        p = robot.home_pose + rng.uniform(-1, 1, 6) * np.array([0.08, 0.08, 0.05, 0.08, 0.08, 0.1])
        if robot.check(p).ok:
            out.append(p)
    return np.array(out)


def test_pose_from_msg_matches_rpy_and_normalizes():
    for p in random_poses(20):
        np.testing.assert_allclose(pose_from_msg(pose_msg(p)), p, atol=1e-12)
        q = 2.5 * rot.rpy_to_quat(p[3:])  # not unit: normalized
        np.testing.assert_allclose(pose_from_msg(pose_msg(p, quat=q)), p, atol=1e-12)


@pytest.mark.parametrize("quat", [(0.0, 0.0, 0.0, 0.0), (float("nan"), 0.0, 0.0, 1.0)])
def test_pose_from_msg_rejects_bad_quaternion(quat):
    with pytest.raises(ValueError):
        pose_from_msg(pose_msg(load_robot().home_pose, quat=quat))


class InProcess:
    """IkNode + a probe node in one private rclpy context on a reserved domain, spun in a thread."""

    def __init__(self, params=()):
        self.params = list(params)

    def __enter__(self):
        self.domain = rosproc.allocate_domain()
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.domain,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = IkNode(context=self.ctx, parameter_overrides=self.params)
        self.probe = rclpy.create_node("ikn_probe", context=self.ctx)
        self.joints, self.diags = [], []
        self.probe.create_subscription(JointState, "/hexaglide/ik/joint_states", self.joints.append, 10)
        self.probe.create_subscription(DiagnosticArray, "/diagnostics", self.diags.append, 10)
        self.pub = self.probe.create_publisher(PoseStamped, "/hexaglide/setpoint/pose", 10)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.ex.add_node(self.probe)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        rosproc.wait_for(lambda: self.pub.get_subscription_count() >= 1, 20.0)
        rosproc.wait_for(lambda: self.probe.count_publishers("/hexaglide/ik/joint_states") >= 1, 20.0)
        return self

    def _spin(self):
        while self.running and self.ctx.ok():
            self.ex.spin_once(timeout_sec=0.05)

    def __exit__(self, *exc):
        self.running = False
        self.thread.join(5.0)
        self.ex.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.ctx)
        rosproc.release_domain(self.domain)

    def errors(self):
        return [s for a in self.diags for s in a.status
                if s.name == "ik_solver: setpoints" and s.level == DiagnosticStatus.ERROR]


def test_joint_states_equal_robot_ik():
    robot = load_robot()
    poses = random_poses(5, seed=7)
    with InProcess() as t:
        for p in poses:
            t.pub.publish(pose_msg(p))
        rosproc.wait_for(lambda: len(t.joints) >= len(poses), 20.0)
    for p, js in zip(poses, t.joints):
        assert list(js.name) == [f"slider_{i}" for i in range(1, 7)]
        assert js.header.frame_id == "hexaglide_base"
        assert (js.header.stamp.sec, js.header.stamp.nanosec) == (12, 345)
        np.testing.assert_allclose(js.position, robot.ik(p), rtol=0, atol=1e-12)
    assert not t.errors()


@pytest.mark.parametrize("case, expect", [
    ("stroke", "stroke_high"),        # translation along the rails beyond the slider stroke
    ("unreachable", "reach"),         # 3 m above home: no leg reaches
    ("frame", "not 'hexaglide_base'"),
    ("zero_quaternion", "norm"),
])
def test_bad_pose_gives_diagnostic_and_no_joint_state(case, expect):
    robot = load_robot()
    bad = robot.home_pose.copy()
    frame, quat = "hexaglide_base", None
    if case == "stroke":
        bad[0] += float(np.max(robot.lam_max)) + 0.2
    elif case == "unreachable":
        bad[2] += 3.0
    elif case == "frame":
        frame = "world"
    else:
        quat = (0.0, 0.0, 0.0, 0.0)
    good = random_poses(1, seed=3)[0]
    with InProcess() as t:
        t.pub.publish(pose_msg(bad, frame=frame, quat=quat))
        rosproc.wait_for(lambda: t.errors(), 20.0)
        t.pub.publish(pose_msg(good))
        rosproc.wait_for(lambda: t.joints, 20.0)
        time.sleep(0.2)
    err = t.errors()[0]
    text = err.message + " " + " ".join(f"{kv.key} {kv.value}" for kv in err.values)
    assert expect in text, text
    # the only joint state is the good pose's: the bad one produced none (reliable, in-order topic)
    assert len(t.joints) == 1
    assert np.all(np.isfinite(t.joints[0].position))
    np.testing.assert_allclose(t.joints[0].position, robot.ik(good), atol=1e-12)


def test_robot_config_parameter_selects_the_model():
    rough = load_robot("hexaglide_rough.yaml")
    p = random_poses(1, seed=11)[0]
    with InProcess([Parameter("robot_config", value="hexaglide_rough.yaml"),
                    Parameter("frame_id", value="rig_base")]) as t:
        assert t.node.frame_id == "rig_base"
        t.pub.publish(pose_msg(p, frame="rig_base"))
        rosproc.wait_for(lambda: t.joints, 20.0)
    assert t.joints[0].header.frame_id == "rig_base"
    np.testing.assert_allclose(t.joints[0].position, rough.ik(p), atol=1e-12)
