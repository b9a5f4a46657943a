"""Shared helpers (no tests) of the multi-process controller tests: motion-law setpoint stream, diagnostics,
services and parameters of the controller and the mock drives, the rig's processes."""
from __future__ import annotations

import os
import threading
import time

import numpy as np

from hexaglide_hil.sea.motion_laws import thesis_law
from rosproc import params, wait_for

W = 2 * np.pi * 0.7
BASE = "hexaglide_base"
TEST_NODE = "hexaglide_test_probe"          # the in-test node (RosTestNode) that publishes the setpoints


def law1(robot, t, amp):
    """Thesis motion law 1 (Table 2-3) with x amplitude ``amp``: pose, twist, acceleration (K, 6)."""
    return thesis_law("law1", robot.home_pose, amplitude=amp).sample(np.atleast_1d(np.asarray(t, dtype=float)))


class SetpointStream:
    """Publishes motion law 1 as MultiDOFJointTrajectory (31 points, 10 ms apart) at 100 Hz from a thread, with
    the publisher QoS ``qos`` (default: reliable, depth 10)."""

    def __init__(self, rt, robot, amp, qos=10):
        from trajectory_msgs.msg import MultiDOFJointTrajectory
        from hexaglide_hil import setpoint_msgs as spm
        self.spm = spm
        self.pub = rt.publisher(spm.TRAJECTORY_TOPIC, MultiDOFJointTrajectory, qos)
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
                    p, tw, ac = law1(self.robot, now - self.t0 + offs, self.amp)
                    msg = self.spm.make_trajectory(int(now * 1e9), BASE, offs, p, tw, ac)
                self.pub.publish(msg)
            time.sleep(0.01)

    def stop(self):
        self.alive = False
        self.th.join(2)


def diag(rt, name):
    from diagnostic_msgs.msg import DiagnosticArray
    msgs = rt.subscribe_collect("/diagnostics", DiagnosticArray)
    for m in reversed(list(msgs)):
        for s in m.status:
            if s.name == name:
                return {kv.key: kv.value for kv in s.values}
    return {}


def state(rt):
    return diag(rt, "controller: state").get("state")


def trigger(rt, name, timeout=60.0):
    """Call a controller service (it answers when the real-time core reports the outcome)."""
    from std_srvs.srv import Trigger
    return rt.call_service(Trigger, f"/hexaglide/controller/{name}", Trigger.Request(), timeout=timeout)


def rms_while(rt, seconds):
    """RMS and max TCP position error [m] (x, y, z) over ``seconds`` of tracking, from the adapter's statistics."""
    assert trigger(rt, "reset_statistics").success
    t_end = time.time() + seconds
    while time.time() < t_end:
        assert state(rt) in ("tracking", None), f"left tracking: {diag(rt, 'controller: state').get('reason')}"
        time.sleep(0.2)
    n0 = len(rt.messages("/diagnostics"))
    wait_for(lambda: len(rt.messages("/diagnostics")) > n0 + 2, 10)
    tr = diag(rt, "controller: tracking")
    assert int(tr["samples"]) > 0.5 * seconds * 50, f"only {tr['samples']} tracking-error samples while tracking"
    rms = np.array([float(tr[f"rms_{d}"]) for d in "xyz"])
    mx = np.array([float(tr[f"max_{d}"]) for d in "xyz"])
    return rms, mx


def set_param(rt, name, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    req = SetParameters.Request()
    req.parameters = [Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                                string_value=value))]
    res = rt.call_service(SetParameters, "/hexaglide/controller/set_parameters", req, timeout=20)
    assert res.results[0].successful, res.results[0].reason


def start_rig(proc_manager, can_bus):
    """mock_drives + controller with the rig's drive configuration (4 ms SYNC, its heartbeat and TPDO timeouts)."""
    mock = proc_manager.start("hexaglide_drivers", "mock_drives", ros_args=params(**can_bus.mock_params(),
                                                                                  realtime_priority=30))
    mock.wait_for_log(r"mock drives up", timeout=60)
    # the test process publishes the setpoints beside its own rclpy node: a stream that arrives late on a loaded
    # machine is covered by its 300 ms preview (the setpoint supervision, not the cycle, is what it relaxes)
    ctl = proc_manager.start("hexaglide_hil", "controller", ros_args=params(
        **can_bus.controller_params(), **{"supervisor.stall_timeout": 0.3, "supervisor.max_extrapolation": 0.1},
        setpoint_publishers=[TEST_NODE]))
    return mock, ctl


def mock_states(rt):
    from diagnostic_msgs.msg import DiagnosticArray
    msgs = rt.subscribe_collect("/diagnostics", DiagnosticArray)
    out = {}
    for m in list(msgs):
        for s in m.status:
            if s.name.startswith("mock_drives: slider_"):
                out[s.name.split(": ")[1]] = s.message.split(" (")[0]
    return out


def set_mock_fault(rt, text):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    req = SetParameters.Request()
    req.parameters = [Parameter(name="inject_fault", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                                          string_value=text))]
    res = rt.call_service(SetParameters, "/hexaglide/mock_drives/set_parameters", req, timeout=20)
    assert res.results[0].successful, res.results[0].reason


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def armed_and_tracking(proc_manager, can_bus, rt, robot):
    mock, ctl = start_rig(proc_manager, can_bus)
    wait_for(lambda: diag(rt, "controller: state").get("homed") == "True", 90,
             message="controller did not boot and home the mock drives")
    stream = SetpointStream(rt, robot, amp=0.05)
    stream.on.set()
    r = trigger(rt, "arm")
    assert r.success, r.message
    wait_for(lambda: state(rt) == "tracking", 30)
    wait_for(lambda: set(mock_states(rt).values()) == {"OPERATION ENABLED"}, 10)
    return mock, ctl, stream
