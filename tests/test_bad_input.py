"""Bad input from outside the process, through ROS, while the rig tracks (the fault matrix: docs/faults.md).

A test process publishes malformed and dangerous setpoints beside a valid stream: each is rejected with its reason
on /diagnostics (``controller: setpoints``), no command leaves the limits, the node stays up and keeps tracking the
valid stream. Also: a 1 kHz flood, a publisher of another message type on the setpoint topic, and runtime
parameter changes that are invalid or cannot take effect.
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np
import pytest

from hil_helpers import BASE, armed_and_tracking, diag, law1, state
from rosproc import RosTestNode, wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow]

WRONG_TYPE_PUBLISHER = """
import time, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("wrong_type_publisher")
pub = node.create_publisher(String, "/hexaglide/setpoint/trajectory", 10)
while rclpy.ok():
    pub.publish(String(data="not a trajectory"))
    time.sleep(0.05)
"""


def _traj(robot, now, offs=None, frame=BASE, stamp=None, amp=0.05, t0=0.0):
    from hexaglide_hil import setpoint_msgs as spm
    offs = np.arange(3) * 0.01 if offs is None else np.asarray(offs, dtype=float)
    p, tw, ac = law1(robot, now - t0 + offs, amp)
    return spm.make_trajectory(int((now if stamp is None else stamp) * 1e9), frame, offs, p, tw, ac), p, tw, ac


def _cases(robot, t0):
    """(name, expected words of the rejection, builder(now) -> message)."""

    def with_pose(fn):
        def build(now):
            msg, p, tw, ac = _traj(robot, now, t0=t0)
            fn(msg, p, tw, ac)
            return msg
        return build

    def nan_pose(msg, p, tw, ac):
        msg.points[1].transforms[0].translation.x = math.nan

    def inf_twist(msg, p, tw, ac):
        msg.points[0].velocities[0].linear.z = math.inf

    def huge(msg, p, tw, ac):
        msg.points[2].transforms[0].translation.y = 1e300

    def zero_quat(msg, p, tw, ac):
        r = msg.points[0].transforms[0].rotation
        r.x = r.y = r.z = r.w = 0.0

    def long_quat(msg, p, tw, ac):
        msg.points[1].transforms[0].rotation.w = 2.0

    def far(msg, p, tw, ac):
        for pt in msg.points:
            pt.transforms[0].translation.x += 1e4                  # 10 km away

    def unsorted(msg, p, tw, ac):
        msg.points[0].time_from_start, msg.points[2].time_from_start = (msg.points[2].time_from_start,
                                                                        msg.points[0].time_from_start)

    def duplicate_time(msg, p, tw, ac):
        msg.points[1].time_from_start = msg.points[0].time_from_start

    def two_transforms(msg, p, tw, ac):
        msg.points[0].transforms.append(msg.points[0].transforms[0])

    def empty(now):
        msg, *_ = _traj(robot, now, t0=t0)
        msg.points = []
        return msg

    return [
        ("NaN pose", "non-finite", with_pose(nan_pose)),
        ("Inf twist", "non-finite", with_pose(inf_twist)),
        ("huge value", "workspace", with_pose(huge)),
        ("zero quaternion", "quaternion norm 0", with_pose(zero_quat)),
        ("non-unit quaternion", "quaternion norm", with_pose(long_quat)),
        ("10 km away", "workspace", with_pose(far)),
        ("unsorted points", "not strictly increasing", with_pose(unsorted)),
        ("duplicate point times", "not strictly increasing", with_pose(duplicate_time)),
        ("mismatched arrays", "expected exactly 1 transform", with_pose(two_transforms)),
        ("empty trajectory", "at least one point", empty),
        ("wrong frame", "wrong frame_id", lambda now: _traj(robot, now, frame="world", t0=t0)[0]),
        ("stamp in the past", ("stale on arrival", "time going backwards"),
         lambda now: _traj(robot, now, stamp=now - 30.0, t0=t0)[0]),
        ("stamp in the future", "in the future", lambda now: _traj(robot, now, stamp=now + 30.0, t0=t0)[0]),
    ]


def _rejected_with(rt, words: str | tuple[str, ...], n0: int) -> bool:
    d = diag(rt, "controller: setpoints")
    words = (words,) if isinstance(words, str) else words
    return int(d.get("setpoints_rejected", 0)) > n0 and any(w in d.get("last_rejection", "") for w in words)


def test_bad_setpoints_rejected_with_reason_commands_in_limits_node_up(proc_manager, can_bus):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    from hexaglide_kinematics import load_robot

    robot = load_robot()
    with RosTestNode() as rt:
        rt.subscribe_collect("/diagnostics", DiagnosticArray)
        cmds = rt.subscribe_collect("/hexaglide/sliders/command", JointState)
        mock, ctl, stream = armed_and_tracking(proc_manager, can_bus, rt, robot)
        bad = rt.publisher("/hexaglide/setpoint/trajectory", MultiDOFJointTrajectory)
        try:
            for name, words, build in _cases(robot, stream.t0):
                n0 = int(diag(rt, "controller: setpoints").get("setpoints_rejected", 0))
                t_end = time.monotonic() + 20.0
                while not _rejected_with(rt, words, n0):                # the valid stream goes on meanwhile
                    assert time.monotonic() < t_end, (name, diag(rt, "controller: setpoints"))
                    bad.publish(build(time.time()))
                    time.sleep(0.05)
                assert ctl.alive(), name
            assert state(rt) == "tracking"
            # a 1 kHz flood of valid setpoints: the node keeps up (it keeps only the newest) and stays tracking
            t_end = time.monotonic() + 2.0
            while time.monotonic() < t_end:
                bad.publish(_traj(robot, time.time(), offs=np.arange(31) * 0.01, t0=stream.t0)[0])
                time.sleep(0.001)
            time.sleep(0.5)
            assert ctl.alive() and state(rt) == "tracking"
            # pose setpoints with bad quaternions (trajectories paused: pose messages are then evaluated)
            stream.on.clear()
            wait_for(lambda: state(rt) == "holding", 10)
            pose_pub = rt.publisher("/hexaglide/setpoint/pose", PoseStamped)
            from hexaglide_hil import setpoint_msgs as spm
            n0 = int(diag(rt, "controller: setpoints").get("setpoints_rejected", 0))
            t_end = time.monotonic() + 20.0
            while not _rejected_with(rt, "quaternion norm", n0):
                assert time.monotonic() < t_end, diag(rt, "controller: setpoints")
                m = spm.make_pose_stamped(int(time.time() * 1e9), BASE, robot.home_pose)
                m.pose.orientation.w = 3.0
                pose_pub.publish(m)
                time.sleep(0.05)
            stream.on.set()
            wait_for(lambda: state(rt) == "tracking", 30)
            # another message type on the setpoint topic, from another process: DDS refuses the match, the node
            # reports it
            wrong = proc_manager.start_cmd([sys.executable, "-c", WRONG_TYPE_PUBLISHER], name="wrong_type")
            wait_for(lambda: "another message type" in diag(rt, "controller: setpoints").get("last_rejection", ""),
                     30, message="the wrong-type publisher was not reported")
            wrong.stop()
            assert ctl.alive() and state(rt) == "tracking"
            # runtime parameters: invalid or not changeable at runtime -> refused with a reason
            for pname, ptype, field, value, words in (
                    ("feedforward", ParameterType.PARAMETER_STRING, "string_value", "magic", "expected one of"),
                    ("command_lead", ParameterType.PARAMETER_DOUBLE, "double_value", 0.01, "read-only"),
                    ("publish_rate", ParameterType.PARAMETER_DOUBLE, "double_value", 1e6, "")):
                req = SetParameters.Request()
                req.parameters = [Parameter(name=pname, value=ParameterValue(type=ptype, **{field: value}))]
                res = rt.call_service(SetParameters, "/hexaglide/controller/set_parameters", req, timeout=20)
                assert not res.results[0].successful, pname
                assert words.lower() in res.results[0].reason.lower(), (pname, res.results[0].reason)
            # every command stayed inside the stroke, and no backstop was needed
            pos = np.array([m.position for m in cmds])
            assert pos.shape[0] > 100
            assert np.all(np.isfinite(pos)) and np.all(pos >= robot.lam_min) and np.all(pos <= robot.lam_max)
            assert diag(rt, "controller: state").get("command_backstop_hits") == "0"
        finally:
            stream.stop()
    assert ctl.alive() and mock.alive()
