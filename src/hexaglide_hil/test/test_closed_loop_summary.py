"""The closed-loop part of the hil_session summary (bringup/closed_loop_summary.py): the loop account told truthfully
(closed the whole time / opened and why / never closed / safe stop), the slider-force criteria, the poses put on the
sea model's time, and the HIL-vs-offline table (plain values in, no ROS)."""
import math

import numpy as np

from hexaglide_hil.bringup.closed_loop_summary import (ClosedLoopMonitor, closed_loop_summary, force_lines,
                                                       loop_state_lines)
from hexaglide_hil.sea.motion_stats import motion_stats

MEAN = np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0])
CLOSED = {"loop_state": "closed", "loop_closed_s": "120.0", "loop_open_s": "0.0", "loop_closed_fraction": "1.0",
          "loop_openings": "0", "loop_open_reason": "", "loop_open_now": "", "mode": "running", "reason": "",
          "supervisor_state": "watching", "supervisor_reason": "", "predicted_force_ratio_max": "0.31",
          "model_time": "120.0", "wrench_samples": "12000", "aero_clipped": "0", "delay_compensation": "0.045",
          "loop_delay_s": "0.03", "loop_delay_limit_s": "0.124"}


def _motion(t, scale=1.0):
    p = np.tile(MEAN, (t.size, 1))
    p[:, 0] += 0.19 + scale * 0.005 * np.sin(2 * math.pi * 0.8 * t)
    p[:, 2] += scale * 0.004 * np.sin(2 * math.pi * 0.64 * t + 1.0)
    p[:, 4] += 0.12 + scale * 0.0013 * np.sin(2 * math.pi * 0.8 * t + 0.3)
    return p


def test_closed_the_whole_time():
    lines, out = loop_state_lines(CLOSED)
    text = "\n".join(lines)
    assert "closed 120.0 s of 120.0 s" in text and "the whole time" in text
    assert out["loop_openings"] == 0 and out["mode"] == "running"


def test_opened_says_why_and_a_safe_stop_is_not_hidden():
    kv = dict(CLOSED, loop_state="open", loop_closed_s="6.5", loop_open_s="53.5", loop_closed_fraction="0.108",
              loop_openings="1", loop_open_reason="safe stop: supervisor: predicted slider force 87 %",
              loop_last_change_s="6.5", loop_open_now="safe stop: supervisor: predicted slider force 87 %",
              mode="stopped", reason="supervisor: predicted slider force 87 %", supervisor_state="stopping")
    text = "\n".join(loop_state_lines(kv)[0])
    assert "closed 6.5 s of 60.0 s" in text and "opened 1 time(s)" in text and "the whole time" not in text
    assert "opened last because: safe stop: supervisor" in text
    assert "SEA MODEL STOPPED (stopped)" in text


def test_never_closed_and_no_status():
    assert "NEVER CLOSED" in loop_state_lines({"loop_state": "waiting", "loop_open_now": "no balance wrench yet"})[0][0]
    lines, out = loop_state_lines(None)
    assert "unknown" in lines[0] and out["loop_state"] == "unknown"


def test_force_criteria():
    out = {}
    line = force_lines([310.0, 280, 300, 305, 290, 299], [1000.0] * 6, 0.8, out)[0]
    assert "31.0 %" in line and "below 80 %" in line and "not reached" in line and out["force_ok"]
    out = {}
    line = force_lines([999.8, 500, 500, 500, 500, 500], [1000.0] * 6, 0.8, out)[0]
    assert "NOT below" in line and "REACHED" in line and out["clamp_hit"] and not out["force_ok"]
    assert "not reported" in force_lines([], [], 0.8, {})[0]


def test_monitor_puts_poses_on_model_time_and_tables_against_offline():
    t = np.arange(0.0, 120.0, 0.02)
    offline = motion_stats(t, _motion(t), MEAN, skip=30.0)
    mon = ClosedLoopMonitor()
    wall0 = 1.7e9
    for k in range(0, 121):                              # status once a second: stamp = wall0 + model time
        mon.add_status(wall0 + k, dict(CLOSED, model_time=f"{float(k):.3f}"))
    for tk, p in zip(t, _motion(t)):
        mon.add_pose(wall0 + tk, p)
    mon.add_pose(wall0 - 5.0, MEAN)                      # before the sea model started: left out
    tm, poses = mon.poses_in_model_time()
    assert tm[0] >= 0 and abs(tm[0]) < 1e-6 and len(tm) == len(t)
    lines, out = mon.summary([300.0] * 6, [1000.0] * 6, skip=30.0, offline=offline)
    text = "\n".join(lines)
    assert "the whole time" in text and "below 80 %" in text
    assert out["fidelity"]["passed"], text
    # a HIL that moves 10 % more than the offline truth fails the 5 % criterion, and the table says so
    lines, out = closed_loop_summary(CLOSED, t, _motion(t, 1.1), skip=30.0, offline=offline)
    assert out["fidelity"]["passed"] is False


def test_too_short_for_the_table_says_so():
    t = np.arange(0.0, 40.0, 0.02)
    lines, out = closed_loop_summary(CLOSED, t, _motion(t), skip=30.0, offline=None)
    assert out["fidelity"] is None and "not computed" in lines[-1]


def test_overlay_gives_the_sea_model_the_identified_payload(tmp_path):
    """hil_session --overlay: the controller's parameters, and the identified payload for the sea model's
    compensation (closed loop), unless the session config names one itself."""
    from hexaglide_hil.bringup.hil_session import apply_overlay, load_session_config
    f = tmp_path / "overlay.yaml"
    f.write_text("payload: {mass: 10.4, com: [-0.03, 0.0, 1.1], inertia: [4.8, 4.0, 0.8, 0, 0.2, 0]}\n"
                 "controller:\n  ros__parameters: {command_lead: 0.004}\n")
    cfg = apply_overlay(load_session_config(), str(f))
    assert cfg["controller_params"]["command_lead"] == 0.004
    assert cfg["sea_state_params"]["compensation.payload_overlay"] == str(f.resolve())
    cfg = load_session_config()
    cfg["sea_state_params"]["compensation.payload_overlay"] = "mine.yaml"
    assert apply_overlay(cfg, str(f))["sea_state_params"]["compensation.payload_overlay"] == "mine.yaml"
    g = tmp_path / "no_payload.yaml"
    g.write_text("controller:\n  ros__parameters: {command_lead: 0.004}\n")
    assert "compensation.payload_overlay" not in apply_overlay(load_session_config(), str(g))["sea_state_params"]
