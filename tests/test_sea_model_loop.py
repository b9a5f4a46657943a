"""The complete HIL loop in CI, every part its installed executable:

    sea_model -> /hexaglide/setpoint/trajectory -> controller (adapter -> real-time core) -> CAN -> mock_drives (plant + rotor thrust
    model + mock balance) -> /hexaglide/balance/wrench -> sea_model (inertial compensation with the controller's
    /hexaglide/platform/command) -> ...

Asserts the loop runs stably: the controller tracks, the sea model never safe-stops, the compensated wrench is the
rotor thrust (payload weight and inertia removed), the thrust moves the floater downwind and pitches it. Prints the
measured loop delay (setpoint -> measured platform pose) and the wrench age.

The drives run the rig's configuration (config/drives.yaml: 4 ms SYNC, its heartbeat and TPDO timeouts) on the
test's CAN bus (udp_multicast in the run's private network namespace); the loop runs 60 s and must not fault.
"""
from __future__ import annotations

import math
import time

import numpy as np
import pytest

from rosproc import RosTestNode, params, wait_for

pytestmark = [pytest.mark.ros, pytest.mark.slow,
              pytest.mark.xfail(reason="issue 18 (open): after the continuity blend, wrench queue, grid sampling and "
                                       "soft-start fixes a ~6 Hz mode still grows once the aero ramp passes ~20 %; the "
                                       "force guard then safe-stops the sea model (docs/sea_model.md)", strict=False)]

LOOP_DURATION = 60.0      # [s] closed loop with no fault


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


def test_full_hil_loop_sea_model_controller_can_mock_drives(proc_manager, can_bus):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped, WrenchStamped
    from sensor_msgs.msg import JointState
    from hexaglide_drivers.aero_model import RotorThrustModel
    from hexaglide_hil.setpoint_msgs import pose_stamped_to_pose

    mock = proc_manager.start("hexaglide_drivers", "mock_drives", ros_args=params(
        **can_bus.mock_params(), aero_model="rotor_thrust", realtime_priority=30))
    ctl = proc_manager.start("hexaglide_hil", "controller", ros_args=params(**can_bus.controller_params()))
    with RosTestNode() as rt:
        rt.subscribe_collect("/diagnostics", DiagnosticArray)
        wait_for(lambda: _status(rt, "controller: state")[2].get("homed") == "True", 120,
                 message="controller did not boot and home the mock drives")
        r = _trigger(rt, "arm")
        assert r.success, r.message
        sea = proc_manager.start("hexaglide_hil", "sea_model", ros_args=params(**{
            "waves.kind": "jonswap", "waves.hs": 3.0, "waves.tp": 10.0, "waves.ramp_time": 30.0,
            "aero.ramp_time": 3.0, "diagnostics_period": 0.5}))
        sea.wait_for_log(r"sea_model ready", timeout=60)
        comp = rt.subscribe_collect("/hexaglide/sea_model/aero_wrench", WrenchStamped)
        states = rt.subscribe_collect("/hexaglide/sea_model/floater_state", JointState)
        poses = rt.subscribe_collect("/hexaglide/platform/pose", PoseStamped)
        wait_for(lambda: _status(rt, "controller: state")[2].get("state") == "tracking", 60,
                 message="controller did not soft-start onto the sea model's setpoints")
        assert _trigger(rt, "reset_statistics").success
        t_end = time.time() + LOOP_DURATION
        ctl_states = set()
        modes = set()
        while time.time() < t_end:
            time.sleep(0.5)
            lvl, msg, kv = _status(rt, "hexaglide/sea_model")
            modes.add(kv.get("mode"))
            ctl_states.add(_status(rt, "controller: state")[2].get("state"))
            assert ctl.alive() and sea.alive() and mock.alive()
            # (the verdicts below, as soon as they are known: a safe stop or a controller leaving tracking ends it)
            assert modes <= {"running"}, f"sea model left 'running' after {LOOP_DURATION - (t_end - time.time()):.1f}" \
                                         f" s: {modes} ({msg})"
            assert ctl_states == {"tracking"}, f"the controller left tracking: {ctl_states}"
        lvl, msg, kv = _status(rt, "hexaglide/sea_model")
        ctl_state = _status(rt, "controller: state")[2].get("state")
        timing = _status(rt, "controller: timing")[2]
        print("controller timing:", {k: timing.get(k) for k in ("cycles", "missed_deadlines", "period_jitter_p99_ms",
                                                                 "compute_p99_ms", "setpoint_to_rpdo_p99_ms")})
        assert ctl_states == {"tracking"}, f"the controller left tracking: {ctl_states}"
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
        # the rig tracks the sea model's setpoints (every cycle's record, seen by the adapter)
        tr = _status(rt, "controller: tracking")[2]
        assert int(tr["samples"]) > 0.5 * LOOP_DURATION * 50
        rms = np.array([float(tr[f"rms_{d}"]) for d in ("x", "y", "z", "roll", "pitch", "yaw")])
        print(f"TCP tracking RMS: x {rms[0] * 1e3:.3f} mm, z {rms[2] * 1e3:.3f} mm, pitch "
              f"{math.degrees(rms[4]):.4f} deg")
        assert rms[0] < 5e-3 and rms[2] < 5e-3
        _trigger(rt, "disarm")
    assert sea.stop() is not None
    assert "Traceback" not in sea.log_text()
