"""Record, re-drive, compare (issue 16): a simulated HIL session A is recorded; a second session B re-drives A's
setpoints into the live controller (``hil_session --replay A``: no sea_state runs); ``report A B`` lays them side
by side on the sea's own time.

The bound proved: the setpoint B's controller was commanded equals A's sample for sample (RMS difference below
1 um / 0.001 deg, residual lag below one 4 ms cycle), so the platform trajectories of the two runs differ by no more
than the two tracking errors together: RMS(pose_B - pose_A) <= RMS(e_A) + RMS(e_B) + 0.05 mm, and below the 1 mm
tracking bound of the rig (issue 10)."""
from __future__ import annotations

import math
import pytest

pytestmark = pytest.mark.timeout(600)

DURATION = 10.0          # [s] of sea in the reference session


def _session(proc_manager, name, bags, *args):
    p = proc_manager.start("hexaglide_hil", "hil_session", ["--bags-dir", str(bags), *args],
                           log_path=bags.parent / f"{name}.log")
    rc = p.wait(400)
    assert rc == 0, p.log_tail(80)
    got = [d for d in bags.iterdir() if (d / "metadata.yaml").exists()]
    assert len(got) == 1, got
    return p, got[0]


@pytest.fixture(scope="module")
def redriven(tmp_path_factory, request):
    from rosproc import ProcessManager, ros_env
    tmp = tmp_path_factory.mktemp("redrive")
    pm = ProcessManager(ros_env(), tmp / "logs")
    request.addfinalizer(pm.stop_all)
    _, bag_a = _session(pm, "session_a", tmp / "a", "--duration", str(DURATION), "--note", "reference run")
    p_b, bag_b = _session(pm, "session_b", tmp / "b", "--replay", str(bag_a), "--duration", "60",
                          "--note", "re-drive of the reference run")
    return bag_a, bag_b, p_b, tmp


def _controller_states(s) -> str:
    """The controller's state changes in session ``s`` on the sea's time: why two runs differ, when they do."""
    from hexaglide_hil.recording.report_metrics import sea_time
    t, _ = s.error
    offset, seen, out = sea_time(s).offset, None, []
    for ti, state in zip(t, s.error_states):
        if state != seen:
            out.append(f"{ti - offset:.2f} s {state}")
            seen = state
    return ", ".join(out)


def test_redrive_session_ends_with_the_recorded_sea(redriven):
    _, _, p_b, _ = redriven
    log = p_b.log_text()
    assert "robot config matches the bag" in log
    assert "the re-driven setpoints ended" in log
    assert "started sea_state" not in log and "started sea_model" not in log


def test_redrive_reproduces_the_commanded_trajectory_within_the_tracking_error(redriven):
    from hexaglide_hil.recording.report_compare import compare_metrics
    from hexaglide_hil.recording.session_data import load_limits, load_session
    bag_a, bag_b, p_b, _ = redriven
    a, b = load_session(bag_a, progress=False), load_session(bag_b, progress=False)
    m = compare_metrics([a, b], load_limits())
    (_, how_a), (_, how_b) = m["sea_time"]
    assert how_a.startswith("sea clock") and how_b.startswith("sea clock"), m["sea_time"]
    assert b.sea_description.startswith("re-drive of " + bag_a.name)

    # the reference bag holds the sea from before its t = 0 (hil_session starts the sea once the recorder listens)
    from hexaglide_hil.recording.report_metrics import sea_time
    assert a.setpoint[0][0] - sea_time(a).offset < 0.0, "the bag lost the beginning of the sea"
    sp = m["setpoint"]
    assert sp["overlap_s"] > DURATION
    d = sp["rms_diff"][1]
    assert max(d[:3]) < 1e-6 and max(d[3:]) < math.radians(1e-3), d
    assert abs(sp["lag_s"][1]) < 0.004, sp["lag_s"]

    e_a, e_b = m["tracking"]
    pose = m["pose"]["rms_diff"][1]
    why = (f"controller A: {_controller_states(a)}; controller B: {_controller_states(b)}; "
           + " ".join(ln for ln in p_b.log_text().splitlines() if "replay: " in ln and "lateness" in ln))
    for k, dof in enumerate(("x", "y", "z")):
        bound = e_a["rms"][dof] + e_b["rms"][dof] + 5e-5
        assert pose[k] <= bound, f"{dof}: {pose[k]:.3e} m > {bound:.3e} m; {why}"
        assert pose[k] < 1e-3, f"{dof}: {pose[k]:.3e} m; {why}"


def test_report_compares_the_two_runs(redriven):
    bag_a, bag_b, _, tmp = redriven
    from hexaglide_hil.recording.report import main as report_main
    out = tmp / "report"
    assert report_main([str(bag_a), str(bag_b), "--out", str(out), "--labels", "reference,redrive",
                        "--no-progress"]) == 0
    summary = (out / "summary.md").read_text()
    assert "reference run" in summary and "re-drive of the reference run" in summary
    row = next(ln for ln in summary.splitlines() if ln.startswith("| setpoint RMS difference to the reference, "
                                                                   "position [mm]"))
    assert float(row.split("|")[3]) < 1e-3, row
    assert "measured platform pose RMS difference" in summary
    assert not any("not the same experiment" in ln for ln in summary.splitlines()), summary
    assert any(out.glob("*.html"))
