"""Multi-process tests of the HIL controller at the rig's 4 ms cycle: mock drives, controller (adapter + real-time
core), each its installed executable, on the test's CAN bus (udp_multicast in the run's private namespace).

The test process publishes the setpoints itself (motion law 1 of thesis Table 2-3, x = A sin(2 pi 0.7 t)) so it
can stop the stream (stall), fuzz it, and switch the feedforward at runtime in the same run. Tracking figures come
from the adapter's ``controller: tracking`` status, which sees every cycle's record of the core.
"""
from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest

from hil_helpers import (BASE, SetpointStream, armed_and_tracking, diag, law1, mock_states, pid_alive, rms_while,
                         set_mock_fault, set_param, start_rig, state, trigger)
from rosproc import RosTestNode, wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow]

def test_law1_tracking_feedforward_stall_estop_and_fuzz(proc_manager, can_bus):
    from hexaglide_kinematics import load_robot
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool

    robot = load_robot()
    mock, ctl = start_rig(proc_manager, can_bus)
    with RosTestNode() as rt:
        rt.subscribe_collect("/diagnostics", __import__("diagnostic_msgs.msg", fromlist=["DiagnosticArray"]).DiagnosticArray)
        cmds = rt.subscribe_collect("/hexaglide/sliders/command", JointState)
        wait_for(lambda: diag(rt, "controller: state").get("homed") == "True", 90,
                 message="controller did not boot and home the mock drives")
        # the setpoint subscriptions are best effort (docs/controller.md, "Setpoint QoS"): this stream's
        # best-effort publisher matches only such a subscription, so the tracking below proves it
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        subs = wait_for(lambda: [i for i in rt.node.get_subscriptions_info_by_topic(
            "/hexaglide/setpoint/trajectory") if i.node_name == "controller"], 30)
        assert subs[0].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT     # (discovery carries no depth)
        # 0.05 m amplitude: with feedforward none (a pure position command) the drives' CSP servo lags v / Kv,
        # which must stay inside the following-error window (drives.yaml) at the peak velocity
        stream = SetpointStream(rt, robot, amp=0.05,
                                qos=QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        try:
            # no motion unless armed: setpoints streamed while disarmed are ignored
            stream.on.set()
            time.sleep(1.0)
            assert state(rt) == "disarmed"
            r = trigger(rt, "arm")
            assert r.success, r.message
            wait_for(lambda: state(rt) == "tracking", 30, message="no soft start -> tracking")
            time.sleep(1.0)

            # motion law 1 with the full-model feedforward, then without (pure position command), in the same run
            rms_full, max_full = rms_while(rt, 8.0)
            set_param(rt, "feedforward", "none")
            wait_for(lambda: diag(rt, "controller: state").get("feedforward") == "none", 10)
            wait_for(lambda: state(rt) == "tracking", 30)
            time.sleep(1.5)
            rms_none, _ = rms_while(rt, 8.0)
            set_param(rt, "feedforward", "full")
            print(f"law 1 TCP x RMS: full feedforward {rms_full[0] * 1e3:.3f} mm (max {max_full[0] * 1e3:.3f}), "
                  f"none {rms_none[0] * 1e3:.3f} mm")
            assert rms_full[0] < 1.0e-3                       # the test's bound; the tight figure is the benchmark's
            assert rms_full[0] < 0.5 * rms_none[0]            # the feedforward cuts the RMS error substantially

            # stall -> jerk-limited stop and hold -> smooth resume
            wait_for(lambda: state(rt) == "tracking", 30)
            stream.on.clear()
            wait_for(lambda: state(rt) == "holding", 10, message="no stop after the setpoint stall")
            stream.on.set()
            wait_for(lambda: state(rt) == "tracking", 30, message="no resume after the stall")

            # fuzzed setpoints over DDS: every command stays inside the limits
            rng = np.random.default_rng(7)
            spm = stream.spm

            def fuzz(now):
                offs = np.arange(3) * 0.01
                p, tw, ac = law1(robot, now - stream.t0 + offs, 0.05)
                k = rng.integers(0, 5)
                if k == 0:
                    p[1, 0] = np.nan
                elif k == 1:
                    p[:, :3] += rng.normal(0, 1.0, 3)
                elif k == 2:
                    tw += rng.normal(0, 30, tw.shape)
                elif k == 3:
                    return spm.make_trajectory(int((now - 1.0) * 1e9), BASE, offs, p, tw, ac)
                return spm.make_trajectory(int(now * 1e9), BASE, offs, p, tw, ac)
            n0 = len(cmds)
            def rejected() -> int:
                return int(diag(rt, "controller: setpoints").get("setpoints_rejected", "0"))
            r0 = rejected()
            stream.fuzz = fuzz
            # until the adapter has taken (and refused) 100 bad ones: with depth 1 it takes only the newest, so on a
            # loaded machine fewer than the 100 Hz sent (33 refused in 5 s once)
            wait_for(lambda: rejected() > r0 + 100, 90, message="fewer than 100 fuzzed setpoints refused")
            time.sleep(1.0)
            stream.fuzz = None
            lim_v = robot.v_max * (1 + 1e-6)
            got = list(cmds)[n0:]
            assert len(got) > 50
            for m in got:
                pos, vel = np.array(m.position), np.array(m.velocity)
                assert np.all(np.isfinite(pos)) and np.all(pos >= robot.lam_min) and np.all(pos <= robot.lam_max)
                assert np.all(np.abs(vel) <= lim_v)
            assert rejected() > 100
            assert diag(rt, "controller: state").get("command_backstop_hits") == "0"

            # e-stop topic -> quick stop of all drives; no arming until recovered
            wait_for(lambda: state(rt) in ("tracking", "soft_start", "holding"), 30)
            rt.publisher("/hexaglide/estop", Bool).publish(Bool(data=True))
            wait_for(lambda: state(rt) == "estop", 10, message="e-stop topic ignored")
            assert not trigger(rt, "arm").success
            r = trigger(rt, "recover")
            assert r.success, r.message
            r = trigger(rt, "arm")
            assert r.success, r.message
            wait_for(lambda: state(rt) == "tracking", 30)
            r = trigger(rt, "disarm")
            assert r.success
            wait_for(lambda: state(rt) == "disarmed", 20)
            timing = diag(rt, "controller: timing")
            print("timing:", timing)
            assert int(timing["cycles"]) > 1000
        finally:
            stream.stop()
    assert ctl.stop(20) is not None and mock.alive()


def test_drive_fault_synchronized_stop_recover_then_adapter_killed_core_parks(proc_manager, can_bus):
    """EMCY on slider 3 -> the controller leaves tracking and the master halts all six; recover + arm; then SIGKILL
    of the controller adapter: the real-time core notices, soft-parks inside the limits, disables the drives and
    exits."""
    from hexaglide_kinematics import load_robot
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    robot = load_robot()
    with RosTestNode() as rt:
        rt.subscribe_collect("/diagnostics", DiagnosticArray)
        true_js = rt.subscribe_collect("/hexaglide/mock/joint_states", JointState)
        mock, ctl, stream = armed_and_tracking(proc_manager, can_bus, rt, robot)
        try:
            set_mock_fault(rt, "emcy 3")
            wait_for(lambda: state(rt) == "fault", 10, message="drive fault not seen by the controller")
            assert "slider_3" in diag(rt, "controller: state").get("reason", "")
            # synchronized halt: no drive stays in OPERATION ENABLED
            wait_for(lambda: len(mock_states(rt)) == 6 and "OPERATION ENABLED" not in mock_states(rt).values(),
                     10, message=f"not all six halted: {mock_states(rt)}")
            set_mock_fault(rt, "clear 3")
            r = trigger(rt, "recover")
            assert r.success, r.message
            r = trigger(rt, "arm")
            assert r.success, r.message
            wait_for(lambda: state(rt) == "tracking", 30)
            wait_for(lambda: set(mock_states(rt).values()) == {"OPERATION ENABLED"}, 10)
            core_pid = int(diag(rt, "controller: state")["core_pid"])
            n0 = len(true_js)
            ctl.popen.send_signal(signal.SIGKILL)
            ctl.wait(10)
            # the core parks (jerk-limited, soft limits) and disables: power off, brakes hold
            wait_for(lambda: set(mock_states(rt).values()) == {"READY TO SWITCH ON"}, 40,
                     message=f"the drives were not parked and disabled: {mock_states(rt)}")
            wait_for(lambda: not pid_alive(core_pid), 20, message="the core did not exit after its adapter died")
            lam = np.array([m.position for m in list(true_js)[n0:]])
            assert lam.shape[0] > 10
            assert np.all(lam >= robot.lam_min) and np.all(lam <= robot.lam_max)
            assert np.abs(lam[-1] - robot.ik(robot.home_pose)).max() < 2e-3     # at the park (home) pose
        finally:
            stream.stop()
    assert mock.alive()


def test_core_killed_drives_quick_stop_and_adapter_reports_it(proc_manager, can_bus):
    """SIGKILL of the real-time core while tracking: the drives quick-stop on SYNC / master heartbeat loss, the
    adapter says so on /diagnostics and exits with an error code."""
    from hexaglide_kinematics import load_robot
    from diagnostic_msgs.msg import DiagnosticArray

    robot = load_robot()
    with RosTestNode() as rt:
        rt.subscribe_collect("/diagnostics", DiagnosticArray)
        mock, ctl, stream = armed_and_tracking(proc_manager, can_bus, rt, robot)
        try:
            core_pid = int(diag(rt, "controller: state")["core_pid"])
            with open(f"/proc/{core_pid}/stat") as f:        # the adapter's child, not a recycled pid
                assert int(f.read().rsplit(")", 1)[1].split()[1]) == ctl.pid
            os.kill(core_pid, signal.SIGKILL)
            wait_for(lambda: "OPERATION ENABLED" not in mock_states(rt).values(), 10,
                     message=f"mock drives did not stop after the core died: {mock_states(rt)}")
            assert set(mock_states(rt).values()) <= {"QUICK STOP ACTIVE", "FAULT"}, mock_states(rt)
            wait_for(lambda: diag(rt, "controller: state").get("core_alive") == "False", 10,
                     message="the adapter did not report the dead core")
            status = [s for m in rt.messages("/diagnostics") for s in m.status if s.name == "controller: state"][-1]
            assert status.level == b"\x02" and "core exited" in status.message, status
            assert ctl.wait(20) == 3
        finally:
            stream.stop()
    assert mock.alive()
