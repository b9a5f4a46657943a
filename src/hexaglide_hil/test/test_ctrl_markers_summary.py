"""Unit tests of the marker array, the session statistics and the bring-up helpers."""
import numpy as np

from builtin_interfaces.msg import Time
from visualization_msgs.msg import Marker

from hexaglide_hil.bringup.hil_session import find_executable, load_session_config, ros_params
from hexaglide_hil.control.markers import robot_markers
from hexaglide_hil.bringup.session_summary import SessionStats
from hexaglide_kinematics import load_robot


def test_markers_cover_rails_sliders_legs_platform_payload():
    robot = load_robot()
    pose = robot.home_pose.copy()
    pose[0] = 0.1
    lam = robot.ik(pose)
    arr = robot_markers(robot, lam, pose, Time(sec=1))
    ns = {m.ns for m in arr.markers}
    assert {"rails", "sliders", "legs", "platform", "payload"} <= ns
    legs = next(m for m in arr.markers if m.ns == "legs")
    assert legs.type == Marker.LINE_LIST and len(legs.points) == 12
    # every leg keeps its length: |A0_i B_i| = l_i
    p = np.array([[q.x, q.y, q.z] for q in legs.points]).reshape(6, 2, 3)
    np.testing.assert_allclose(np.linalg.norm(p[:, 1] - p[:, 0], axis=1), robot.leg_length, atol=1e-9)
    sliders = [m for m in arr.markers if m.ns == "sliders"]
    assert len(sliders) == 6 and abs(sliders[0].pose.position.x - (robot.a[0, 0] + lam[0])) < 1e-12
    assert all(m.header.frame_id == "hexaglide_base" for m in arr.markers)


def test_session_stats_rms_max_and_report():
    st = SessionStats()
    tracking = {"samples": "2", "rms_x": "0.002", "max_x": "0.003", "rms_roll": "0.01", "max_roll": "0.01"}
    tracking.update({f"peak_force_slider_{i + 1}": "450.0" if i == 5 else "100.0" for i in range(6)})
    tracking.update({f"max_force_slider_{i + 1}": "450.0" for i in range(6)})
    st.add_diagnostic("controller: tracking", tracking)
    st.add_diagnostic("controller: timing", {"cycles": "100", "missed_deadlines": "0", "missed_fraction": "0",
                                             "period_ms": "4", "transport": "udp_multicast", "realtime": "True"})
    st.add_diagnostic("controller: state", {"state": "tracking", "feedforward": "full"})
    st.collecting = True
    st.add_diagnostic("controller: state", {"state": "holding", "reason": "setpoint stall"})
    assert st.n_err == 2
    assert st.rms[0] == 0.002 and st.err_max[0] == 0.003 and st.peak_force[5] == 450.0
    text = st.report()
    assert "slider_6:   450.0 N of   450.0 N (100.0 %)" in text
    assert "missed deadlines 0 (0.000 %), SYNC period 4 ms over udp_multicast (SCHED_FIFO)" in text
    assert "left tracking during the run: holding: setpoint stall" in text


def test_bringup_helpers():
    args = ros_params({"overrides": "{cycle: {period: 0.01}}", "port": 5, "on": True, "v": [1, 2]})
    assert args == ["--ros-args", "-p", 'overrides:="{cycle: {period: 0.01}}"', "-p", "port:=5",
                    "-p", "on:=true", "-p", "v:=[1,2]"]
    cfg = load_session_config()
    assert cfg["mode"] in ("prescribed", "closed_loop") and cfg["duration"] > 0
    assert find_executable("hexaglide_hil", "no_such_executable") is None
