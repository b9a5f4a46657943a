"""Installed executables of every package started as real processes (real rclpy, localhost discovery, own domain).

Each test starts what it needs through the shared harness (rosproc.py) and stops it by pid. Executables whose entry
module is not written yet are skipped with the missing file named (and only then).
"""
from __future__ import annotations

import os
import time

import numpy as np
import pytest

import rosproc
from rosproc import RosTestNode, installed_executable, missing_entry_reason, params, wait_for

pytestmark = pytest.mark.ros


def _skip_if_absent(pkg: str, exe: str) -> None:
    reason = missing_entry_reason(pkg, exe)
    if reason:
        pytest.skip(reason)
    installed_executable(pkg, exe)  # written but not built: a clear failure that says to run scripts/setup.sh


def _pose_msg(pose, frame="hexaglide_base"):
    from geometry_msgs.msg import PoseStamped

    from hexaglide_kinematics import rotations as rot

    m = PoseStamped()
    m.header.frame_id = frame
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in pose[:3])
    q = rot.rpy_to_quat(np.asarray(pose[3:], dtype=float))
    m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w = (float(v) for v in q)
    return m


# ---------------------------------------------------------------------------------------------------------------
# hexaglide_kinematics
# ---------------------------------------------------------------------------------------------------------------
def test_ik_solver_process_publishes_robot_ik(proc_manager):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from sensor_msgs.msg import JointState

    from hexaglide_kinematics import load_robot

    robot = load_robot()
    rng = np.random.default_rng(2024)
    poses = []
    while len(poses) < 4:
        p = robot.home_pose + rng.uniform(-1, 1, 6) * np.array([0.1, 0.08, 0.05, 0.08, 0.08, 0.1])
        if robot.check(p).ok:
            poses.append(p)
    bad = robot.home_pose + np.array([0.0, 0.0, 3.0, 0.0, 0.0, 0.0])  # no leg reaches: diagnostic, no joint state

    proc = proc_manager.start("hexaglide_kinematics", "ik_solver", ros_args=params(frame_id="hexaglide_base"))
    proc.wait_for_log(r"ik_solver ready", timeout=60)
    with RosTestNode() as rt:
        joints = rt.subscribe_collect("/hexaglide/ik/joint_states", JointState)
        diags = rt.subscribe_collect("/diagnostics", DiagnosticArray)
        from geometry_msgs.msg import PoseStamped

        pub = rt.publisher("/hexaglide/setpoint/pose", PoseStamped)
        rt.wait_for_subscribers(pub, 1, timeout=30)
        rt.wait_for_publishers("/hexaglide/ik/joint_states", 1, timeout=30)
        pub.publish(_pose_msg(bad))
        for p in poses:
            pub.publish(_pose_msg(p))
        rt.wait_for_messages("/hexaglide/ik/joint_states", len(poses), timeout=30)
        errors = rt.wait_for_messages(
            "/diagnostics", 1, timeout=30,
            predicate=lambda a: any(s.name == "ik_solver: setpoints" and s.level == DiagnosticStatus.ERROR
                                    for s in a.status))
    assert len(joints) == len(poses)  # the unreachable pose gave none
    for p, js in zip(poses, joints):
        assert list(js.name) == [f"slider_{i}" for i in range(1, 7)]
        np.testing.assert_allclose(np.array(js.position), robot.ik(p), rtol=0, atol=1e-9)
    assert "reach" in errors[0].status[0].message
    assert diags
    proc.stop(timeout=15)
    assert proc.clean_exit(), (proc.returncode, proc.stopped_by, proc.log_tail())


def test_ik_solver_bad_config_exits_with_named_error(proc_manager, tmp_path):
    cfg = tmp_path / "broken.yaml"
    cfg.write_text("geometry: {}\n")
    proc = proc_manager.start("hexaglide_kinematics", "ik_solver", ros_args=params(robot_config=str(cfg)))
    rc = proc.wait(60)
    assert rc == 2
    log = proc.log_text()
    assert "broken.yaml" in log and "geometry." in log, log


# ---------------------------------------------------------------------------------------------------------------
# hexaglide_drivers
# ---------------------------------------------------------------------------------------------------------------
def test_can_hub_executable_relays_frames(proc_manager):
    _skip_if_absent("hexaglide_drivers", "can_hub")
    import can

    port = rosproc.free_port()
    proc = proc_manager.start("hexaglide_drivers", "can_hub", args=["--port", port, "--channel", "infra_test"])
    wait_for(lambda: rosproc.port_open(port) or not proc.alive(), 60, message="can_hub did not open its port")
    assert proc.alive(), proc.log_tail()
    url = f"ws://127.0.0.1:{port}/"
    with can.Bus(interface="remote", channel=url) as a, can.Bus(interface="remote", channel=url) as b:
        a.send(can.Message(arbitration_id=0x701, data=[0x05], is_extended_id=False))
        msg = b.recv(timeout=10.0)
    assert msg is not None and msg.arbitration_id == 0x701 and bytes(msg.data) == b"\x05"
    proc.stop(timeout=15)
    assert proc.clean_exit(), (proc.returncode, proc.stopped_by, proc.log_tail())


def test_mock_drives_start_and_answer_on_the_bus(proc_manager, can_hub):
    """mock_drives on a real hub: NMT boot-up / heartbeats of the six slaves on the bus and a balance wrench topic."""
    _skip_if_absent("hexaglide_drivers", "mock_drives")
    import can
    from geometry_msgs.msg import WrenchStamped

    with can.Bus(interface="remote", channel=can_hub.url) as bus:
        proc = proc_manager.start("hexaglide_drivers", "mock_drives",
                                  ros_args=params(interface="remote", port=can_hub.port, channel=can_hub.channel))
        seen: set[int] = set()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(seen) < 6 and proc.alive():
            msg = bus.recv(timeout=0.5)
            if msg is not None and 0x701 <= msg.arbitration_id <= 0x77F:  # NMT error control (boot-up/heartbeat)
                seen.add(msg.arbitration_id - 0x700)
        assert proc.alive(), proc.log_tail()
        assert len(seen) >= 6, f"heartbeats/boot-up seen from node ids {sorted(seen)}:\n{proc.log_tail()}"
    with RosTestNode() as rt:
        rt.subscribe_collect("/hexaglide/balance/wrench", WrenchStamped)
        rt.wait_for_messages("/hexaglide/balance/wrench", 1, timeout=60)
    proc.stop(timeout=15)
    assert proc.clean_exit(), (proc.returncode, proc.stopped_by, proc.log_tail())


# ---------------------------------------------------------------------------------------------------------------
# hexaglide_hil
# ---------------------------------------------------------------------------------------------------------------
def test_sea_state_publishes_setpoints(proc_manager):
    _skip_if_absent("hexaglide_hil", "sea_state")
    from geometry_msgs.msg import PoseStamped
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from hexaglide_kinematics import load_robot

    robot = load_robot()
    proc = proc_manager.start("hexaglide_hil", "sea_state")
    with RosTestNode() as rt:
        rt.subscribe_collect("/hexaglide/setpoint/trajectory", MultiDOFJointTrajectory)
        poses = rt.subscribe_collect("/hexaglide/setpoint/pose", PoseStamped)
        wait_for(lambda: rt.messages("/hexaglide/setpoint/trajectory") or poses or not proc.alive(), 60,
                 message="sea_state published neither /hexaglide/setpoint/trajectory nor /hexaglide/setpoint/pose")
        assert proc.alive(), proc.log_tail()
        traj = rt.messages("/hexaglide/setpoint/trajectory")
    if traj:
        from hexaglide_hil.setpoint_msgs import parse_trajectory

        _, frame, _, p, _, _ = parse_trajectory(traj[0])
        assert frame == "hexaglide_base"
        assert np.all(np.isfinite(p)) and bool(np.all(robot.check(p).ok)), robot.check(p).summary()
    proc.stop(timeout=15)
    assert proc.clean_exit(), (proc.returncode, proc.stopped_by, proc.log_tail())
