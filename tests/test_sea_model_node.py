"""Multi-process test of the installed ``sea_model`` node, closed through an in-test IDEAL-ROBOT STAND-IN.

The stand-in (this test process) executes every setpoint at once: it echoes point 0 of each
/hexaglide/setpoint/trajectory as the controller's commanded state (/hexaglide/platform/command) and measured pose
(/hexaglide/platform/pose), and publishes the balance wrench robot.balance_wrench(pose, twist, accel,
aero = rotor thrust model) on /hexaglide/balance/wrench at 100 Hz, like the mock balance does. The complete loop
with the real controller, CAN and mock drives is tests/test_sea_model_loop.py.
"""
from __future__ import annotations

import gc
import math
import threading
import time

import numpy as np
import pytest

from hexaglide_kinematics import names
from rosproc import RosTestNode, params, wait_for

pytestmark = [pytest.mark.ros]

DIAG = "hexaglide/sea_model"


def _diag(rt):
    from diagnostic_msgs.msg import DiagnosticArray
    msgs = rt.subscribe_collect("/diagnostics", DiagnosticArray)
    for m in reversed(list(msgs)):
        for s in m.status:
            if s.name == DIAG:
                return s.level[0] if isinstance(s.level, bytes) else s.level, s.message, \
                    {kv.key: kv.value for kv in s.values}
    return None, "", {}


class IdealRobot:
    """Echoes the setpoint as commanded/measured state and publishes the balance wrench (thread, 100 Hz)."""

    def __init__(self, rt, robot, aero):
        from geometry_msgs.msg import PoseStamped, WrenchStamped
        from trajectory_msgs.msg import MultiDOFJointTrajectory
        from hexaglide_hil import setpoint_msgs as spm
        self.spm = spm
        self.robot = robot
        self.aero = aero
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from hexaglide_kinematics.ros_node import freeze_startup_objects
        # best effort, as the controller subscribes them (docs/controller.md, "Setpoint QoS")
        self.sps = rt.subscribe_collect("/hexaglide/setpoint/trajectory", MultiDOFJointTrajectory,
                                        QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        self.pub_cmd = rt.publisher("/hexaglide/platform/command", MultiDOFJointTrajectory)
        self.pub_pose = rt.publisher("/hexaglide/platform/pose", PoseStamped)
        self.pub_w = rt.publisher("/hexaglide/balance/wrench", WrenchStamped)
        self.WrenchStamped = WrenchStamped
        self.t0 = time.time()
        self.alive = True
        self.nan_burst = 0
        self.true_aero: list = []
        # the stand-in is the loop's real-time part, in pytest's process: a full garbage collection of that heap
        # paused the process 116-179 ms (measured 2026-12-25; 0.25 s without a wrench opens the loop), so the
        # collector is off while it runs, with everything alive frozen out of the collection that follows
        freeze_startup_objects()
        gc.disable()
        self.th = threading.Thread(target=self._loop, daemon=True)
        self.th.start()

    def _loop(self):
        while self.alive:
            time.sleep(0.01)
            if not self.sps:
                continue
            _, _, _, p, tw, ac = self.spm.parse_trajectory(self.sps[-1])
            pose, twist, acc = p[0], tw[0], ac[0]
            now = time.time()
            ns = int(now * 1e9)
            self.pub_cmd.publish(self.spm.make_trajectory(ns, "hexaglide_base", [0.0], pose[None], twist[None],
                                                          acc[None]))
            self.pub_pose.publish(self.spm.make_pose_stamped(ns, "hexaglide_base", pose))
            a = self.aero.wrench(pose, twist, now - self.t0)
            # as the balance measures it: about the TCP in the platform frame (the mock drives' default)
            w = self.robot.balance_wrench(pose, twist, acc, aero_wrench=a, frame="platform")
            if self.nan_burst > 0:
                w = w * np.nan
                self.nan_burst -= 1
            self.true_aero.append((ns, a))
            m = self.WrenchStamped()
            m.header.stamp = self.spm.ns_to_stamp(ns)
            m.header.frame_id = names.PLATFORM_FRAME
            f, t = m.wrench.force, m.wrench.torque
            f.x, f.y, f.z, t.x, t.y, t.z = (float(v) for v in w)
            self.pub_w.publish(m)

    def stop(self):
        self.alive = False
        self.th.join(2)
        gc.unfreeze()
        gc.enable()


def test_sea_model_node_closed_through_ideal_robot(proc_manager):
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger
    from hexaglide_drivers.aero_model import RotorThrustModel
    from hexaglide_hil import setpoint_msgs as spm
    from hexaglide_kinematics import load_robot

    robot = load_robot()
    aero = RotorThrustModel.from_params({})
    node = proc_manager.start("hexaglide_hil", "sea_model", ros_args=params(**{
        "waves.kind": "regular", "waves.height": 2.0, "waves.period": 9.0, "waves.ramp_time": 10.0,
        "aero.ramp_time": 1.5, "diagnostics_period": 0.5, "limits.safe_stop_time": 1.0,
        "limits.safe_stop_hold": 0.2}))
    node.wait_for_log(r"sea_model ready", timeout=60)
    with RosTestNode() as rt:
        rt.subscribe_collect("/diagnostics", __import__("diagnostic_msgs.msg", fromlist=["DiagnosticArray"]).DiagnosticArray)
        comp = rt.subscribe_collect("/hexaglide/sea_model/aero_wrench", WrenchStamped)
        states = rt.subscribe_collect("/hexaglide/sea_model/floater_state", JointState)
        stand_in = IdealRobot(rt, robot, aero)
        try:
            rt.wait_for_messages("/hexaglide/setpoint/trajectory", 20, timeout=30)
            wait_for(lambda: len(comp) > 100, 30, message="sea_model published no compensated aero wrench")
            time.sleep(6.0)
            # -- setpoint messages: frame, points, finite, inside the clamp box around the mean pose
            sps = list(stand_in.sps)
            stamp, frame, toffs, poses, tws, acs = spm.parse_trajectory(sps[-1])
            assert frame == "hexaglide_base" and poses.shape == (6, 6)
            assert np.allclose(toffs, np.linspace(0.0, 0.1, 6))
            for m in sps[-200:]:
                _, _, _, p, tw, ac = spm.parse_trajectory(m)
                assert np.all(np.isfinite(p)) and np.all(np.isfinite(tw)) and np.all(np.isfinite(ac))
                assert np.all(np.abs(p - robot.home_pose) <= np.array([0.4, 0.3, 0.15, 0.26, 0.26, 0.26]) + 1e-9)
            stamps = [spm.stamp_to_ns(m.header.stamp) for m in sps[-200:]]
            rate = (len(stamps) - 1) / ((stamps[-1] - stamps[0]) * 1e-9)
            print(f"setpoint rate {rate:.1f} Hz (model stamps; printed, not asserted: wall-clock on a shared machine)")
            assert len(sps) > 100
            # -- inertial compensation in the node: the compensated wrench is the thrust model's wrench
            # (payload weight ~98 N and inertia removed); compare against the true aero at the same stamps
            # matched sample by sample through the header stamp the node keeps on the compensated wrench
            truth = dict(stand_in.true_aero)
            pairs = [(m, truth[spm.stamp_to_ns(m.header.stamp)]) for m in list(comp)[-300:]
                     if spm.stamp_to_ns(m.header.stamp) in truth]
            assert len(pairs) > 50, f"only {len(pairs)} compensated samples matched by stamp"
            got = np.array([[m.wrench.force.x, m.wrench.force.z, m.wrench.torque.y] for m, _ in pairs])
            true = np.array([a for _, a in pairs])
            print(f"compensated Fx {got[:, 0].mean():.3f} N (true {true[:, 0].mean():.3f}), Fz {got[:, 1].mean():.3f} "
                  f"N, My {got[:, 2].mean():.3f} N m (true {true[:, 4].mean():.3f})")
            assert got[:, 0].mean() == pytest.approx(true[:, 0].mean(), rel=0.05)
            assert abs(got[:, 1].mean()) < 0.05 * 98.1
            assert got[:, 2].mean() == pytest.approx(true[:, 4].mean(), rel=0.05)
            level, msg, kv = _diag(rt)
            assert kv.get("inertial_compensation_source") == "command", kv
            assert kv.get("mode") == "running"
            # -- the thrust pushes the floater downwind and pitches it (full scale, from the floater state topic)
            js = states[-1]
            surge, pitch = js.position[0], js.position[4]
            print(f"floater surge {surge:.2f} m, pitch {math.degrees(pitch):.2f} deg (full scale)")
            assert surge > 1.0 and pitch > math.radians(0.5)
            # -- non-finite balance samples are rejected and counted
            n_rej0 = int(kv.get("wrench_rejected", "0"))
            stand_in.nan_burst = 20
            wait_for(lambda: int(_diag(rt)[2].get("wrench_rejected", "0")) >= n_rej0 + 10, 10,
                     message="NaN wrench samples not rejected")
            # -- safe stop by service: hold, then ramp to the mean pose; reset restarts
            r = rt.call_service(Trigger, "/hexaglide/sea_model/safe_stop", Trigger.Request(), timeout=20)
            assert r.success
            wait_for(lambda: _diag(rt)[2].get("mode") == "stopped", 20, message="no safe stop")
            assert _diag(rt)[0] == 2   # ERROR while stopped
            _, _, _, p, tw, _ = spm.parse_trajectory(stand_in.sps[-1])
            assert np.allclose(p[0], robot.home_pose, atol=1e-9) and np.allclose(tw[0], 0.0, atol=1e-9)
            r = rt.call_service(Trigger, "/hexaglide/sea_model/reset", Trigger.Request(), timeout=20)
            assert r.success
            wait_for(lambda: _diag(rt)[2].get("mode") == "running", 20)
        finally:
            stand_in.stop()
    assert node.stop() is not None
    assert "Traceback" not in node.log_text()
