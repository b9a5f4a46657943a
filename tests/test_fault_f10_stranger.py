"""Fault F10: a stranger on the network (the fault matrix: docs/faults.md).

Three hosts on one subnet (tests/netlab.py): the rig (mock drives, controller), the tunnel (sea_state) and a
stranger that publishes valid-looking setpoints from a node of its own, then tries to release the e-stop. The
Fast DDS of the PyPI wheels has no DDS-Security plugins (docs/faults.md gives the evidence), so the defence is the
application's: setpoints are accepted only from the nodes in the controller's ``setpoint_publishers`` and only
while armed; while a stranger publishes on the setpoint topics every setpoint is refused, so the rig stops
jerk-limited and holds, and says who on /diagnostics. The e-stop topic can only stop, never release.
"""
from __future__ import annotations

import sys
import time

import numpy as np
import pytest

from hil_helpers import diag, state, trigger
from netlab import NetLab
from rosproc import RosTestNode, installed_executable, params, private_network, udp_port, wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.skipif(not private_network(), reason="needs the test run's private namespace (root)")]

STRANGER = """
import sys, time, numpy as np, rclpy
from std_msgs.msg import Bool
from trajectory_msgs.msg import MultiDOFJointTrajectory
from hexaglide_hil import setpoint_msgs as spm
from hexaglide_kinematics import load_robot
robot = load_robot()
rclpy.init()
node = rclpy.create_node("intruder")
pub = node.create_publisher(MultiDOFJointTrajectory, "/hexaglide/setpoint/trajectory", 10)
estop = node.create_publisher(Bool, "/hexaglide/estop", 10)
t0 = time.time()
try:
    while rclpy.ok():
        now = time.time()
        offs = np.arange(11) * 0.01
        p = np.tile(robot.home_pose, (11, 1)); p[:, 0] += 0.05 * np.sin(now - t0 + offs)   # a slow sway
        pub.publish(spm.make_trajectory(int(now * 1e9), "hexaglide_base", offs, p, np.zeros_like(p),
                                        np.zeros_like(p)))
        estop.publish(Bool(data=False))                 # "release" the e-stop
        rclpy.spin_once(node, timeout_sec=0.01)
except KeyboardInterrupt:
    pass
finally:
    node.destroy_node()
    rclpy.try_shutdown()
"""


def _start(proc_manager, host, pkg: str, exe: str, **values):
    cmd = [*host.prefix, str(installed_executable(pkg, exe)), "--ros-args", *params(**values)]
    return proc_manager.start_cmd(cmd, name=f"{host.name}_{exe}", env={"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})


def test_f10_stranger_setpoints_refused_rig_holds_then_resumes(proc_manager):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from hexaglide_kinematics import load_robot

    robot = load_robot()
    with NetLab() as lab:
        rig, tunnel, stranger = lab.add("rig"), lab.add("tunnel"), lab.add("stranger")
        group = "239.74.163.2"
        rig.ip("route", "add", f"{group}/32", "dev", "lo")
        rig.ip("link", "set", "lo", "multicast", "on")
        bus = {"interface": "udp_multicast", "channel": group, "port": udp_port()}
        mock = _start(proc_manager, rig, "hexaglide_drivers", "mock_drives", **bus, realtime_priority=30)
        mock.wait_for_log("mock drives up", timeout=60)
        ctl = _start(proc_manager, rig, "hexaglide_hil", "controller", **{f"bus_{k}": v for k, v in bus.items()})
        _start(proc_manager, tunnel, "hexaglide_hil", "sea_state", duration=120.0, ramp_time=2.0)
        with RosTestNode(netns_pid=rig.pid, discovery_range="SUBNET") as rt:
            rt.subscribe_collect("/diagnostics", DiagnosticArray)
            true_js = rt.subscribe_collect("/hexaglide/mock/joint_states", JointState)
            wait_for(lambda: diag(rt, "controller: state").get("homed") == "True", 90, message="no boot")
            assert trigger(rt, "arm").success
            wait_for(lambda: state(rt) == "tracking", 60, message="no setpoints from the tunnel host")
            intruder = proc_manager.start_cmd([*stranger.prefix, sys.executable, "-c", STRANGER], name="intruder",
                                              env={"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})
            wait_for(lambda: "/intruder" in diag(rt, "controller: setpoints").get("refused_publishers", ""), 30,
                     message="the stranger's setpoints were not refused")
            status = [s for m in rt.messages("/diagnostics") for s in m.status
                      if s.name == "controller: setpoints"][-1]
            assert status.level == b"\x02" and "/intruder" in status.message
            wait_for(lambda: state(rt) == "holding", 10, message="the rig did not stop while the stranger publishes")
            time.sleep(1.0)     # the plant settles from the jerk-limited stop (0.06 mm of belt sway seen in CI)
            n = len(true_js)
            time.sleep(2.0)
            lam = np.array([m.position for m in list(true_js)[n:]])
            assert lam.shape[0] > 10 and np.ptp(lam, axis=0).max() < 1e-4      # nothing moved: no sway
            assert np.all(lam >= robot.lam_min) and np.all(lam <= robot.lam_max)
            assert state(rt) == "holding"                                       # and no e-stop "release" effect
            assert intruder.stop() is not None                                  # the stranger leaves
            wait_for(lambda: diag(rt, "controller: setpoints").get("refused_publishers") == "none", 30)
            wait_for(lambda: state(rt) == "tracking", 30, message="no resume on the allowed source")
            assert diag(rt, "controller: state").get("command_backstop_hits") == "0"
        assert ctl.alive() and mock.alive()
