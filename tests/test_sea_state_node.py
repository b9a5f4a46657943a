"""The installed `sea_state` executable as a real process: what it publishes, and how it refuses.

Starts ros2_ws/install/hexaglide_hil/lib/hexaglide_hil/sea_state through the shared harness (rosproc.py) on its own
ROS domain (localhost discovery) and checks the messages against the analytic source built by the same library.
"""
from __future__ import annotations

import numpy as np
import pytest

from rosproc import RosTestNode, missing_entry_reason, params, wait_for

pytestmark = pytest.mark.ros

TRAJ = "/hexaglide/setpoint/trajectory"
POSE = "/hexaglide/setpoint/pose"


def _skip_if_absent():
    reason = missing_entry_reason("hexaglide_hil", "sea_state")
    if reason:
        pytest.skip(reason)


def _fit_time(src, pose0, t_guess, span=0.08):
    """The motion time whose analytic pose matches a published point 0 (grid search, then refine)."""
    ts = np.linspace(max(0.0, t_guess - span), t_guess + span, 1601)
    p, _, _ = src.sample(ts)
    k = int(np.argmin(np.abs(p - pose0).sum(axis=1)))
    lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, ts.size - 1)]
    for _ in range(60):                                   # golden-section-like bisection on the error
        m1, m2 = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        e1 = np.abs(src.sample(np.array([m1]))[0][0] - pose0).sum()
        e2 = np.abs(src.sample(np.array([m2]))[0][0] - pose0).sum()
        lo, hi = (lo, m2) if e1 < e2 else (m1, hi)
    return 0.5 * (lo + hi)


def test_sea_state_publishes_the_analytic_jonswap_motion(proc_manager):
    _skip_if_absent()
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from std_srvs.srv import Trigger
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from hexaglide_hil.sea.sea_state_node import DEFAULTS, SEA_KEYS
    from hexaglide_hil.setpoint_msgs import parse_trajectory, pose_stamped_to_pose
    from hexaglide_hil.sea.setpoint_sources import build_source
    from hexaglide_kinematics import load_robot

    duration, ramp = 6.0, 1.5
    over = dict(duration=duration, ramp_time=ramp, autostart=False, exit_when_done=True, rate_hz=50.0,
                **{"jonswap.hs": 8.0, "jonswap.tp": 11.0, "jonswap.seed": 4, "jonswap.n_components": 120})
    proc = proc_manager.start("hexaglide_hil", "sea_state", ros_args=params(**over))
    robot = load_robot()
    spec = {k: DEFAULTS[k] for k in SEA_KEYS}
    spec.update(duration=duration, ramp_time=ramp)
    spec["jonswap"] = dict(spec["jonswap"], hs=8.0, tp=11.0, seed=4, n_components=120)
    src = build_source(spec, robot)

    with RosTestNode() as rt:
        traj = rt.subscribe_collect(TRAJ, MultiDOFJointTrajectory)
        poses = rt.subscribe_collect(POSE, PoseStamped)
        diags = rt.subscribe_collect("/diagnostics", DiagnosticArray)
        proc.wait_for_log(r"publishing JONSWAP", timeout=60)
        # autostart false: the start pose is held, at rest
        held = rt.wait_for_messages(TRAJ, 5, timeout=30)
        for m in held[:5]:
            _, frame, t_off, P, V, A = parse_trajectory(m)
            assert frame == "hexaglide_base" and m.joint_names == ["hexaglide_platform"]
            np.testing.assert_allclose(t_off, np.arange(21) * 0.01, atol=1e-9)     # 20 preview points, 10 ms
            np.testing.assert_allclose(P, np.tile(robot.home_pose, (21, 1)), atol=1e-12)
            assert np.all(V == 0) and np.all(A == 0)
        n_held = len(rt.messages(TRAJ))
        resp = rt.call_service(Trigger, "/hexaglide/sea_state/start")
        assert resp.success, resp.message
        rc = wait_for(lambda: proc.returncode is not None, timeout=60, interval=0.1,
                      message="sea_state did not exit after its finite duration")
        assert proc.returncode == 0, proc.log_tail()
        msgs = rt.messages(TRAJ)
        pose_msgs = rt.messages(POSE)
        diag_msgs = rt.messages("/diagnostics")
    assert rc is not None

    moving = msgs[n_held:]
    assert len(moving) >= 0.5 * duration * 50.0          # most ticks arrive (no timing asserted beyond that)
    parsed = [parse_trajectory(m) for m in moving]
    stamps = np.array([p[0] for p in parsed], dtype=np.int64)
    assert np.all(np.diff(stamps) > 0)
    # the last message is the end of the motion, at rest at the base pose
    _, _, _, P_end, V_end, _ = parsed[-1]
    np.testing.assert_allclose(P_end[0], robot.home_pose, atol=1e-12)
    assert np.all(V_end == 0)
    # every published point equals the analytic source at (fitted motion time + preview offset)
    t_guess = duration - (stamps[-1] - stamps) * 1e-9
    fitted = []
    max_amp = 0.0
    for (stamp, frame, t_off, P, V, A), tg in list(zip(parsed, t_guess))[::7]:
        if np.all(V == 0) and np.allclose(P[0], robot.home_pose, atol=1e-12):
            continue                                      # at rest (the start or the end)
        t = _fit_time(src, P[0], float(np.clip(tg, 0.0, duration)))
        Pe, Ve, Ae = src.sample(t + t_off)
        np.testing.assert_allclose(P, Pe, atol=2e-7)
        np.testing.assert_allclose(V, Ve, atol=2e-5)
        np.testing.assert_allclose(A, Ae, atol=2e-3)
        fitted.append(t)
        max_amp = max(max_amp, float(np.abs(P[0] - robot.home_pose).max()))
    assert len(fitted) > 10 and np.all(np.diff(fitted) > 0)
    assert max_amp > 1e-3                                 # it really moved
    # PoseStamped carries point 0 of the trajectory with the same stamp
    by_stamp = {p[0]: p[3][0] for p in parsed}
    matched = 0
    for pm in pose_msgs:
        s = pm.header.stamp.sec * 1_000_000_000 + pm.header.stamp.nanosec
        if s in by_stamp:
            np.testing.assert_allclose(pose_stamped_to_pose(pm), by_stamp[s], atol=1e-12)
            matched += 1
    assert matched > 0.5 * len(moving)
    # diagnostics: our status, OK, ending in state "done"
    ours = [s for d in diag_msgs for s in d.status if s.name == "sea_state: setpoints"]
    assert ours and all(s.level == b"\x00" for s in ours)
    assert {kv.value for kv in ours[-1].values if kv.key == "state"} == {"done"}


def test_sea_state_refuses_an_oversized_motion(proc_manager):
    _skip_if_absent()
    from diagnostic_msgs.msg import DiagnosticArray
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    with RosTestNode() as rt:
        diags = rt.subscribe_collect("/diagnostics", DiagnosticArray)
        traj = rt.subscribe_collect(TRAJ, MultiDOFJointTrajectory)
        # thesis law 1 at 2 Hz: ~6 m/s at the sliders, far beyond their limit
        proc = proc_manager.start("hexaglide_hil", "sea_state", ros_args=params(
            source="motion_law", **{"motion_law.frequency": 2.0}, duration=10.0, ramp_time=0.0,
            refusal_linger_s=6.0))
        wait_for(lambda: proc.returncode is not None, timeout=60, interval=0.1,
                 message="sea_state did not exit after refusing")
        assert proc.returncode == 2, proc.log_tail()
        log = proc.log_text()
        assert "refused before start" in log and "limits.slider_" in log
        errors = [s for d in rt.messages("/diagnostics") for s in d.status
                  if s.name == "sea_state: setpoints" and s.level == b"\x02"]
        assert errors, "no ERROR diagnostic received before the process exited"
        assert "refused before start" in errors[0].message and "slider_" in errors[0].message
        assert len(rt.messages(TRAJ)) == 0                 # nothing was published to the controller


def test_sea_state_rejects_a_bad_parameter_naming_the_key(proc_manager):
    _skip_if_absent()
    proc = proc_manager.start("hexaglide_hil", "sea_state", ros_args=params(**{"jonswap.tp": -3.0}))
    wait_for(lambda: proc.returncode is not None, timeout=60, interval=0.1)
    assert proc.returncode == 3
    assert "jonswap.tp" in proc.log_text() and "expected a number > 0.0" in proc.log_text()
