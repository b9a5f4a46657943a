"""Fault F9: a network partition between the two hosts of a rig (the fault matrix: docs/faults.md).

Two hosts made by the test (tests/netlab.py: network namespaces on a bridge, addresses only inside them): the
"rig" runs the mock drives and the controller (adapter + real-time core) on a udp_multicast CAN bus routed to its
``lo`` (the group never reaches the link between the hosts); the "tunnel" runs the
sea_state source and a recorder. DDS crosses the link with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET. Cut the link:
the rig stops jerk-limited and holds, inside its limits. Restore it: the rig resumes only with a fresh valid
setpoint. The recorder on the tunnel host keeps what it received.
"""
from __future__ import annotations

import time

import numpy as np
import pytest

from hil_helpers import diag, state, trigger
from netlab import NetLab
from rosproc import RosTestNode, installed_executable, params, private_network, udp_port, wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.skipif(not private_network(), reason="needs the test run's private namespace (root)")]


def _start(proc_manager, host, pkg: str, exe: str, **values):
    cmd = [*host.prefix, str(installed_executable(pkg, exe)), "--ros-args", *params(**values)]
    return proc_manager.start_cmd(cmd, name=f"{host.name}_{exe}", env={"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})


def _read_bag(path):
    from rosbags.highlevel import AnyReader
    with AnyReader([path]) as reader:
        return [(c.topic, t) for c, t, _ in reader.messages()]


def test_f9_partition_rig_holds_and_resumes_only_on_a_fresh_setpoint(proc_manager, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from hexaglide_kinematics import load_robot

    robot = load_robot()
    with NetLab() as lab:
        rig, tunnel = lab.add("rig"), lab.add("tunnel")
        group = "239.74.163.2"
        rig.ip("route", "add", f"{group}/32", "dev", "lo")              # the CAN bus stays on the rig's lo
        rig.ip("link", "set", "lo", "multicast", "on")
        bus = {"interface": "udp_multicast", "channel": group, "port": udp_port()}
        mock = _start(proc_manager, rig, "hexaglide_drivers", "mock_drives", **bus, realtime_priority=30)
        mock.wait_for_log("mock drives up", timeout=60)
        ctl = _start(proc_manager, rig, "hexaglide_hil", "controller",
                     **{f"bus_{k}": v for k, v in bus.items()})
        sea = _start(proc_manager, tunnel, "hexaglide_hil", "sea_state", duration=120.0, ramp_time=2.0)
        rec = _start(proc_manager, tunnel, "hexaglide_hil", "recorder", bag_dir=str(tmp_path), session="tunnel")
        with RosTestNode(netns_pid=rig.pid, discovery_range="SUBNET") as rt:
            rt.subscribe_collect("/diagnostics", DiagnosticArray)
            states = rt.subscribe_collect("/hexaglide/controller/state", String)
            true_js = rt.subscribe_collect("/hexaglide/mock/joint_states", JointState)
            wait_for(lambda: diag(rt, "controller: state").get("homed") == "True", 90,
                     message="the rig did not boot")
            r = trigger(rt, "arm")
            assert r.success, r.message
            wait_for(lambda: state(rt) == "tracking", 60, message="no setpoints from the tunnel host")
            time.sleep(3.0)
            latency = diag(rt, "controller: timing").get("setpoint_to_rpdo_p99_ms")
            print(f"setpoint -> RPDO across the link, p99: {latency} ms")
            n_states = len(states)
            lab.cut("tunnel")
            wait_for(lambda: state(rt) == "holding", 10, message="the rig did not stop on the partition")
            seen = [m.data.split(":")[0] for m in list(states)[n_states:]]
            # jerk-limited stop, then hold (at rest the stop takes one cycle and is seen as holding at once)
            assert seen[0] in ("stopping", "holding") and "holding" in seen[:2], seen
            assert "setpoint stall" in [m.data for m in list(states)[n_states:] if m.data.startswith("holding")][0]
            n_js = len(true_js)
            time.sleep(3.0)
            assert state(rt) == "holding"                                     # no setpoint: no motion
            lam = np.array([m.position for m in list(true_js)[n_js:]])
            assert lam.shape[0] > 20 and np.ptp(lam, axis=0).max() < 1e-4
            assert np.all(lam >= robot.lam_min) and np.all(lam <= robot.lam_max)
            lab.restore("tunnel")
            wait_for(lambda: state(rt) == "tracking", 60, message="the rig did not resume after the link came back")
            seen = [m.data.split(":")[0] for m in list(states)[n_states:]]
            resumed = seen.index("soft_start")
            assert set(seen[:resumed]) <= {"stopping", "holding"} and seen[resumed + 1] == "tracking", seen
            assert diag(rt, "controller: state").get("command_backstop_hits") == "0"
        assert rec.stop() == 0                                               # the recorder closes its bag
        assert ctl.alive() and mock.alive() and sea.alive()
    topics = _read_bag(tmp_path / "tunnel")
    assert sum(1 for t, _ in topics if t == "/hexaglide/setpoint/trajectory") > 100
    got = [t for topic, t in topics if topic == "/hexaglide/sliders/state"]
    assert len(got) > 100
    gaps = np.diff(np.sort(got)) * 1e-9
    assert gaps.max() > 2.0                 # the partition is in the bag as a gap, with data on both sides of it
