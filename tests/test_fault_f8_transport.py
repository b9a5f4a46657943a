"""Fault F8: the CAN transport disappears mid-motion and comes back (the fault matrix: docs/faults.md).

In the test run's private network namespace the CAN bus is udp_multicast on a group of its own; an ``unreachable``
route for that group (``ip route``) makes every send of every process on the bus fail, as an unplugged or
powered-off CAN interface would, while DDS (other groups, unicast) keeps working. Expected: the drives stop by
themselves (SYNC lost -> quick stop), the controller faults with the transport named on /diagnostics, nothing is
commanded while the bus is down, and ``recover`` re-boots the bus (reopen, NMT reset, SDO configuration, homing)
once it is back, after which the rig can be armed again.
"""
from __future__ import annotations

import subprocess
import time

import numpy as np
import pytest

from hil_helpers import armed_and_tracking, diag, mock_states, state, trigger
from rosproc import RosTestNode, private_network, wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _route(action: str, group: str) -> None:
    subprocess.run(["ip", "route", action, "unreachable", f"{group}/32"], check=True, timeout=10)


@pytest.mark.skipif(not private_network(), reason="needs the test run's private network namespace (root)")
def test_f8_transport_lost_and_back_synchronized_stop_fault_and_reboot(proc_manager, can_bus):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from hexaglide_kinematics import load_robot

    assert can_bus.interface == "udp_multicast"
    robot = load_robot()
    with RosTestNode() as rt:
        rt.subscribe_collect("/diagnostics", DiagnosticArray)
        cmds = rt.subscribe_collect("/hexaglide/sliders/command", JointState)
        true_js = rt.subscribe_collect("/hexaglide/mock/joint_states", JointState)
        mock, ctl, stream = armed_and_tracking(proc_manager, can_bus, rt, robot)
        down = False
        try:
            _route("add", can_bus.channel)
            down = True
            wait_for(lambda: state(rt) == "fault", 10, message="the controller did not fault on the lost bus")
            wait_for(lambda: diag(rt, "controller: bus").get("transport_error", "none") != "none", 10,
                     message="no transport error on /diagnostics")
            err = diag(rt, "controller: bus")["transport_error"]
            assert "send" in err or "no frame" in err, err
            n_cmd, n_true = len(cmds), len(true_js)
            time.sleep(2.0)                                   # the bus stays down
            # nothing commanded while it was down: the controller holds the measured position
            held = np.array([m.position for m in list(cmds)[n_cmd + 2:]])
            assert held.shape[0] > 10 and np.ptp(held, axis=0).max() < 1e-6, np.ptp(held, axis=0)
            lam = np.array([m.position for m in list(true_js)[n_true:]])
            assert np.all(lam >= robot.lam_min) and np.all(lam <= robot.lam_max)
            assert np.ptp(lam[-10:], axis=0).max() < 1e-4    # the drives stopped by themselves
            r = trigger(rt, "recover")
            assert not r.success and "re-boot failed" in r.message, r.message   # still down: refused, says why
            _route("del", can_bus.channel)
            down = False
            wait_for(lambda: diag(rt, "controller: state").get("phase") == "booting", 10)
            wait_for(lambda: diag(rt, "controller: state").get("phase") == "running"
                     and diag(rt, "controller: state").get("homed") == "True"
                     and diag(rt, "controller: bus").get("transport_error") == "none", 60,
                     message="the core did not re-boot the bus once it was back")
            r = trigger(rt, "recover")
            assert r.success, r.message
            wait_for(lambda: state(rt) == "disarmed", 10)
            r = trigger(rt, "arm")
            assert r.success, r.message
            wait_for(lambda: state(rt) == "tracking", 30, message="no tracking after the bus came back")
            wait_for(lambda: set(mock_states(rt).values()) == {"OPERATION ENABLED"}, 10)
            assert diag(rt, "controller: state").get("command_backstop_hits") == "0"
        finally:
            if down:
                _route("del", can_bus.channel)
            stream.stop()
