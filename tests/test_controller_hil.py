"""Multi-process tests of the HIL controller at the rig's 4 ms cycle: mock drives, controller (adapter + real-time
core), each its installed executable, on the test's CAN bus (udp_multicast in the run's private namespace).

The test process publishes the setpoints itself (motion law 1 of thesis Table 2-3, x = A sin(2 pi 0.7 t)) so it
can stop the stream (stall), fuzz it, and switch the feedforward at runtime in the same run. Tracking figures come
from the adapter's ``controller: tracking`` status, which sees every cycle's record of the core.
"""
from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from rosproc import RosTestNode, params, wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow]

W = 2 * np.pi * 0.7
BASE = "hexaglide_base"


def _law1(robot, t, amp):
    t = np.atleast_1d(t)
    p = np.tile(robot.home_pose, (t.shape[0], 1))
    tw = np.zeros_like(p)
    ac = np.zeros_like(p)
    p[:, 0] = amp * np.sin(W * t)
    tw[:, 0] = amp * W * np.cos(W * t)
    ac[:, 0] = -amp * W * W * np.sin(W * t)
    return p, tw, ac


class SetpointStream:
    """Publishes motion law 1 as MultiDOFJointTrajectory (6 points, 10 ms apart) at 100 Hz from a thread."""

    def __init__(self, rt, robot, amp):
        from trajectory_msgs.msg import MultiDOFJointTrajectory
        from hexaglide_hil import setpoint_msgs as spm
        self.spm = spm
        self.pub = rt.publisher(spm.TRAJECTORY_TOPIC, MultiDOFJointTrajectory)
        self.robot = robot
        self.amp = amp
        self.t0 = time.time()
        self.on = threading.Event()
        self.alive = True
        self.fuzz = None
        self.th = threading.Thread(target=self._loop, daemon=True)
        self.th.start()

    def _loop(self):
        offs = np.arange(31) * 0.01          # 300 ms preview: tolerant of late messages on a loaded machine
        while self.alive:
            if self.on.is_set():
                now = time.time()
                if self.fuzz is not None:
                    msg = self.fuzz(now)
                else:
                    p, tw, ac = _law1(self.robot, now - self.t0 + offs, self.amp)
                    msg = self.spm.make_trajectory(int(now * 1e9), BASE, offs, p, tw, ac)
                self.pub.publish(msg)
            time.sleep(0.01)

    def stop(self):
        self.alive = False
        self.th.join(2)


def _diag(rt, name):
    from diagnostic_msgs.msg import DiagnosticArray
    msgs = rt.subscribe_collect("/diagnostics", DiagnosticArray)
    for m in reversed(list(msgs)):
        for s in m.status:
            if s.name == name:
                return {kv.key: kv.value for kv in s.values}
    return {}


def _state(rt):
    return _diag(rt, "controller: state").get("state")


def _trigger(rt, name, timeout=60.0):
    """Call a controller service (it answers when the real-time core reports the outcome)."""
    from std_srvs.srv import Trigger
    return rt.call_service(Trigger, f"/hexaglide/controller/{name}", Trigger.Request(), timeout=timeout)


def _rms_while(rt, seconds):
    """RMS and max TCP position error [m] (x, y, z) over ``seconds`` of tracking, from the adapter's statistics."""
    assert _trigger(rt, "reset_statistics").success
    t_end = time.time() + seconds
    while time.time() < t_end:
        assert _state(rt) in ("tracking", None), f"left tracking: {_diag(rt, 'controller: state').get('reason')}"
        time.sleep(0.2)
    n0 = len(rt.messages("/diagnostics"))
    wait_for(lambda: len(rt.messages("/diagnostics")) > n0 + 2, 10)
    tr = _diag(rt, "controller: tracking")
    assert int(tr["samples"]) > 0.5 * seconds * 50, f"only {tr['samples']} tracking-error samples while tracking"
    rms = np.array([float(tr[f"rms_{d}"]) for d in "xyz"])
    mx = np.array([float(tr[f"max_{d}"]) for d in "xyz"])
    return rms, mx


def _set_param(rt, name, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    req = SetParameters.Request()
    req.parameters = [Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                                string_value=value))]
    res = rt.call_service(SetParameters, "/hexaglide/controller/set_parameters", req, timeout=20)
    assert res.results[0].successful, res.results[0].reason


def _start_rig(proc_manager, can_bus):
    """mock_drives + controller with the rig's drive configuration (4 ms SYNC, its heartbeat and TPDO timeouts)."""
    mock = proc_manager.start("hexaglide_drivers", "mock_drives", ros_args=params(**can_bus.mock_params(),
                                                                                  realtime_priority=30))
    mock.wait_for_log(r"mock drives up", timeout=60)
    # the test process publishes the setpoints beside its own rclpy node: a stream that arrives late on a loaded
    # machine is covered by its 300 ms preview (the setpoint supervision, not the cycle, is what it relaxes)
    ctl = proc_manager.start("hexaglide_hil", "controller", ros_args=params(
        **can_bus.controller_params(), **{"supervisor.stall_timeout": 0.3, "supervisor.max_extrapolation": 0.1}))
    return mock, ctl


def test_law1_tracking_feedforward_stall_estop_and_fuzz(proc_manager, can_bus):
    from hexaglide_kinematics import load_robot
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool

    robot = load_robot()
    mock, ctl = _start_rig(proc_manager, can_bus)
    with RosTestNode() as rt:
        rt.subscribe_collect("/diagnostics", __import__("diagnostic_msgs.msg", fromlist=["DiagnosticArray"]).DiagnosticArray)
        cmds = rt.subscribe_collect("/hexaglide/sliders/command", JointState)
        wait_for(lambda: _diag(rt, "controller: state").get("homed") == "True", 90,
                 message="controller did not boot and home the mock drives")
        # 0.05 m amplitude: with feedforward none (a pure position command) the drives' CSP servo lags v / Kv,
        # which must stay inside the following-error window (drives.yaml) at the peak velocity
        stream = SetpointStream(rt, robot, amp=0.05)
        try:
            # no motion unless armed: setpoints streamed while disarmed are ignored
            stream.on.set()
            time.sleep(1.0)
            assert _state(rt) == "disarmed"
            r = _trigger(rt, "arm")
            assert r.success, r.message
            wait_for(lambda: _state(rt) == "tracking", 30, message="no soft start -> tracking")
            time.sleep(1.0)

            # motion law 1 with the full-model feedforward, then without (pure position command), in the same run
            rms_full, max_full = _rms_while(rt, 8.0)
            _set_param(rt, "feedforward", "none")
            wait_for(lambda: _diag(rt, "controller: state").get("feedforward") == "none", 10)
            wait_for(lambda: _state(rt) == "tracking", 30)
            time.sleep(1.5)
            rms_none, _ = _rms_while(rt, 8.0)
            _set_param(rt, "feedforward", "full")
            print(f"law 1 TCP x RMS: full feedforward {rms_full[0] * 1e3:.3f} mm (max {max_full[0] * 1e3:.3f}), "
                  f"none {rms_none[0] * 1e3:.3f} mm")
            assert rms_full[0] < 1.0e-3                       # the test's bound; the tight figure is the benchmark's
            assert rms_full[0] < 0.5 * rms_none[0]            # the feedforward cuts the RMS error substantially

            # stall -> jerk-limited stop and hold -> smooth resume
            wait_for(lambda: _state(rt) == "tracking", 30)
            stream.on.clear()
            wait_for(lambda: _state(rt) == "holding", 10, message="no stop after the setpoint stall")
            stream.on.set()
            wait_for(lambda: _state(rt) == "tracking", 30, message="no resume after the stall")

            # fuzzed setpoints over DDS: every command stays inside the limits
            rng = np.random.default_rng(7)
            spm = stream.spm

            def fuzz(now):
                offs = np.arange(3) * 0.01
                p, tw, ac = _law1(robot, now - stream.t0 + offs, 0.05)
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
            stream.fuzz = fuzz
            time.sleep(5.0)
            stream.fuzz = None
            lim_v = robot.v_max * (1 + 1e-6)
            got = list(cmds)[n0:]
            assert len(got) > 50
            for m in got:
                pos, vel = np.array(m.position), np.array(m.velocity)
                assert np.all(np.isfinite(pos)) and np.all(pos >= robot.lam_min) and np.all(pos <= robot.lam_max)
                assert np.all(np.abs(vel) <= lim_v)
            assert int(_diag(rt, "controller: setpoints").get("setpoints_rejected", "0")) > 100
            assert _diag(rt, "controller: state").get("command_backstop_hits") == "0"

            # e-stop topic -> quick stop of all drives; no arming until recovered
            wait_for(lambda: _state(rt) in ("tracking", "soft_start", "holding"), 30)
            rt.publisher("/hexaglide/estop", Bool).publish(Bool(data=True))
            wait_for(lambda: _state(rt) == "estop", 10, message="e-stop topic ignored")
            assert not _trigger(rt, "arm").success
            r = _trigger(rt, "recover")
            assert r.success, r.message
            r = _trigger(rt, "arm")
            assert r.success, r.message
            wait_for(lambda: _state(rt) == "tracking", 30)
            r = _trigger(rt, "disarm")
            assert r.success
            wait_for(lambda: _state(rt) == "disarmed", 20)
            timing = _diag(rt, "controller: timing")
            print("timing:", timing)
            assert int(timing["cycles"]) > 1000
        finally:
            stream.stop()
    assert ctl.stop(20) is not None and mock.alive()


def _mock_states(rt):
    from diagnostic_msgs.msg import DiagnosticArray
    msgs = rt.subscribe_collect("/diagnostics", DiagnosticArray)
    out = {}
    for m in list(msgs):
        for s in m.status:
            if s.name.startswith("mock_drives: slider_"):
                out[s.name.split(": ")[1]] = s.message.split(" (")[0]
    return out


def _set_mock_fault(rt, text):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    req = SetParameters.Request()
    req.parameters = [Parameter(name="inject_fault", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                                          string_value=text))]
    res = rt.call_service(SetParameters, "/hexaglide/mock_drives/set_parameters", req, timeout=20)
    assert res.results[0].successful, res.results[0].reason


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _armed_and_tracking(proc_manager, can_bus, rt, robot):
    mock, ctl = _start_rig(proc_manager, can_bus)
    wait_for(lambda: _diag(rt, "controller: state").get("homed") == "True", 90,
             message="controller did not boot and home the mock drives")
    stream = SetpointStream(rt, robot, amp=0.05)
    stream.on.set()
    r = _trigger(rt, "arm")
    assert r.success, r.message
    wait_for(lambda: _state(rt) == "tracking", 30)
    wait_for(lambda: set(_mock_states(rt).values()) == {"OPERATION ENABLED"}, 10)
    return mock, ctl, stream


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
        mock, ctl, stream = _armed_and_tracking(proc_manager, can_bus, rt, robot)
        try:
            _set_mock_fault(rt, "emcy 3")
            wait_for(lambda: _state(rt) == "fault", 10, message="drive fault not seen by the controller")
            assert "slider_3" in _diag(rt, "controller: state").get("reason", "")
            # synchronized halt: no drive stays in OPERATION ENABLED
            wait_for(lambda: len(_mock_states(rt)) == 6 and "OPERATION ENABLED" not in _mock_states(rt).values(),
                     10, message=f"not all six halted: {_mock_states(rt)}")
            _set_mock_fault(rt, "clear 3")
            r = _trigger(rt, "recover")
            assert r.success, r.message
            r = _trigger(rt, "arm")
            assert r.success, r.message
            wait_for(lambda: _state(rt) == "tracking", 30)
            wait_for(lambda: set(_mock_states(rt).values()) == {"OPERATION ENABLED"}, 10)
            core_pid = int(_diag(rt, "controller: state")["core_pid"])
            n0 = len(true_js)
            ctl.popen.send_signal(signal.SIGKILL)
            ctl.wait(10)
            # the core parks (jerk-limited, soft limits) and disables: power off, brakes hold
            wait_for(lambda: set(_mock_states(rt).values()) == {"READY TO SWITCH ON"}, 40,
                     message=f"the drives were not parked and disabled: {_mock_states(rt)}")
            wait_for(lambda: not _pid_alive(core_pid), 20, message="the core did not exit after its adapter died")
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
        mock, ctl, stream = _armed_and_tracking(proc_manager, can_bus, rt, robot)
        try:
            core_pid = int(_diag(rt, "controller: state")["core_pid"])
            with open(f"/proc/{core_pid}/stat") as f:        # the adapter's child, not a recycled pid
                assert int(f.read().rsplit(")", 1)[1].split()[1]) == ctl.pid
            os.kill(core_pid, signal.SIGKILL)
            wait_for(lambda: "OPERATION ENABLED" not in _mock_states(rt).values(), 10,
                     message=f"mock drives did not stop after the core died: {_mock_states(rt)}")
            assert set(_mock_states(rt).values()) <= {"QUICK STOP ACTIVE", "FAULT"}, _mock_states(rt)
            wait_for(lambda: _diag(rt, "controller: state").get("core_alive") == "False", 10,
                     message="the adapter did not report the dead core")
            status = [s for m in rt.messages("/diagnostics") for s in m.status if s.name == "controller: state"][-1]
            assert status.level == b"\x02" and "core exited" in status.message, status
            assert ctl.wait(20) == 3
        finally:
            stream.stop()
    assert mock.alive()
