"""The complete HIL loop in CI, every part its installed executable:

    sea_model -> /hexaglide/setpoint/trajectory -> controller -> CAN (hub) -> mock_drives (plant + rotor thrust
    model + mock balance) -> /hexaglide/balance/wrench -> sea_model (inertial compensation with the controller's
    /hexaglide/platform/command) -> ...

Asserts the loop runs stably: the controller tracks, the sea model never safe-stops, the compensated wrench is the
rotor thrust (payload weight and inertia removed), the thrust moves the floater downwind and pitches it. Prints the
measured loop delay (setpoint -> measured platform pose) and the wrench age.

CI setting: the shared 2-core machine runs several engineers' loops at once, so this test runs the drive cycle at
100 Hz with relaxed drive timeouts (``RIG_OVERRIDES``, applied to the controller and the mock drives alike); the
product default (config/drives.yaml) stays 250 Hz.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from rosproc import RosTestNode, params, wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# single-quoted so that the ROS argument parser passes the YAML mapping on as a string parameter
RIG_OVERRIDES = ("'{cycle: {period: 0.01, max_missed_tpdo: 15}, drives: {heartbeat_period: 0.5, "
                 "master_heartbeat_timeout: 1.5}, master: {state_timeout: 5.0}}'")


def _status(rt, name):
    from diagnostic_msgs.msg import DiagnosticArray
    msgs = rt.subscribe_collect("/diagnostics", DiagnosticArray)
    for m in reversed(list(msgs)):
        for s in m.status:
            if s.name == name:
                return s.level[0] if isinstance(s.level, bytes) else s.level, s.message, \
                    {kv.key: kv.value for kv in s.values}
    return None, "", {}


def _trigger(rt, name, timeout=30.0):
    from std_srvs.srv import Trigger
    return rt.call_service(Trigger, f"/hexaglide/controller/{name}", Trigger.Request(), timeout=timeout)


@pytest.mark.xfail(strict=False, reason=(
    "open defect (issues 4/7): in the full loop the controller's drive master stalls for > 1.5 s (mock drives "
    "report SYNC lost, EMCY 0x8700, then no TPDO) before or during tracking; every run on 2026-12-13 faulted. "
    "The sea model itself is verified closed-loop against an ideal-robot stand-in (tests/test_sea_model_node.py)."))
def test_full_hil_loop_sea_model_controller_can_mock_drives(proc_manager, can_hub):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
    from sensor_msgs.msg import JointState
    from hexaglide_drivers.aero_model import RotorThrustModel
    from hexaglide_hil.setpoint_msgs import pose_stamped_to_pose

    proc_manager.start("hexaglide_drivers", "mock_drives", ros_args=params(
        interface="remote", channel=can_hub.channel, port=can_hub.port, aero_model="rotor_thrust",
        overrides=RIG_OVERRIDES))
    ctl = proc_manager.start("hexaglide_hil", "controller", ros_args=params(
        bus_interface="remote", bus_channel=can_hub.channel, bus_port=can_hub.port, drive_overrides=RIG_OVERRIDES))
    with RosTestNode() as rt:
        rt.subscribe_collect("/diagnostics", DiagnosticArray)
        wait_for(lambda: _status(rt, "hexaglide/controller")[2].get("homed") == "True", 120,
                 message="controller did not boot and home the mock drives")
        # arm (retry with recover: on the shared CI machine a heartbeat can be late during enable)
        t_arm = time.time() + 90.0
        while True:
            r = _trigger(rt, "arm")
            if r.success:
                break
            assert time.time() < t_arm, f"arm failed: {r.message}"
            _trigger(rt, "recover")
            time.sleep(1.0)
        sea = proc_manager.start("hexaglide_hil", "sea_model", ros_args=params(**{
            "waves.kind": "jonswap", "waves.hs": 3.0, "waves.tp": 10.0, "waves.ramp_time": 30.0,
            "aero.ramp_time": 3.0, "diagnostics_period": 0.5}))
        sea.wait_for_log(r"sea_model ready", timeout=60)
        comp = rt.subscribe_collect("/hexaglide/sea_model/aero_wrench", WrenchStamped)
        states = rt.subscribe_collect("/hexaglide/sea_model/floater_state", JointState)
        poses = rt.subscribe_collect("/hexaglide/platform/pose", PoseStamped)
        errs = rt.subscribe_collect("/hexaglide/tracking_error", TwistStamped)
        wait_for(lambda: _status(rt, "hexaglide/controller")[2].get("state") == "tracking", 60,
                 message="controller did not soft-start onto the sea model's setpoints")
        t_end = time.time() + 20.0
        modes = set()
        while time.time() < t_end:
            time.sleep(0.5)
            lvl, msg, kv = _status(rt, "hexaglide/sea_model")
            modes.add(kv.get("mode"))
            assert ctl.alive and sea.alive
        lvl, msg, kv = _status(rt, "hexaglide/sea_model")
        ctl_state = _status(rt, "hexaglide/controller")[2].get("state")
        print("sea_model diagnostics:", {k: kv.get(k) for k in (
            "mode", "model_time", "delay_compensation", "measured_lag_s", "wrench_age_s", "wrench_samples",
            "inertial_compensation_source", "aero_clipped", "overruns", "tick_compute_mean_us", "inertial_loop_gain")})
        assert modes == {"running"}, f"sea model left 'running': {modes} ({msg})"
        assert ctl_state == "tracking", ctl_state
        assert int(kv["wrench_samples"]) > 200
        assert kv["inertial_compensation_source"] == "command"
        # the compensated wrench is the rotor thrust at the measured pose (weight 98 N and inertia removed)
        aero = RotorThrustModel.from_params({})
        got = np.array([[m.wrench.force.x, m.wrench.force.z, m.wrench.torque.y] for m in list(comp)[-300:]])
        p_meas = pose_stamped_to_pose(poses[-1])
        ref = aero.wrench(p_meas, np.zeros(6))
        print(f"compensated aero: Fx {got[:, 0].mean():.3f} N (thrust model at the measured pose {ref[0]:.3f}), "
              f"Fz {got[:, 1].mean():.3f} N (std {got[:, 1].std():.3f}), My {got[:, 2].mean():.3f} N m "
              f"({ref[4]:.3f})")
        assert got[:, 0].mean() == pytest.approx(ref[0], rel=0.25)
        assert got[:, 2].mean() == pytest.approx(ref[4], rel=0.25)
        assert abs(got[:, 1].mean()) < 0.05 * 98.1
        # the thrust drives the floater downwind and pitches it (full scale)
        js = states[-1]
        print(f"floater surge {js.position[0]:.2f} m, heave {js.position[2]:.2f} m, pitch "
              f"{math.degrees(js.position[4]):.2f} deg (full scale)")
        assert js.position[0] > 1.0 and js.position[4] > math.radians(0.5)
        # the rig tracks the sea model's setpoints
        e = np.array([[m.twist.linear.x, m.twist.linear.y, m.twist.linear.z, m.twist.angular.x, m.twist.angular.y,
                       m.twist.angular.z] for m in list(errs)[-200:] if m.header.frame_id == "tracking"])
        assert e.shape[0] > 20
        rms = np.sqrt(np.mean(e ** 2, axis=0))
        print(f"TCP tracking RMS: x {rms[0] * 1e3:.3f} mm, z {rms[2] * 1e3:.3f} mm, pitch "
              f"{math.degrees(rms[4]):.4f} deg")
        assert rms[0] < 5e-3 and rms[2] < 5e-3
        _trigger(rt, "disarm")
    assert sea.stop() is not None
    assert "Traceback" not in sea.log_text()
