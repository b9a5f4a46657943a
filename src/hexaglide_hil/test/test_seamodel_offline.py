"""The offline truth (sea_model --offline) and the HIL-vs-offline comparison (no ROS, no rig)."""
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from hexaglide_hil.sea.loop_sim import HilLoopSim, OfflineTruth
from hexaglide_hil.sea.motion_stats import COMPARED_DOFS, compare_motion, motion_stats
from hexaglide_hil.sea.sea_model import SeaModel, load_sea_config
from hexaglide_hil.sea.sea_model_node import main as sea_model_main
from hexaglide_kinematics import load_robot

MEAN = np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0])


def test_motion_stats_of_known_signals():
    t = np.arange(0, 300, 0.01)
    poses = np.tile(MEAN, (t.size, 1))
    poses[:, 0] += 0.01 + 0.004 * np.sin(2 * math.pi * 0.25 * t)                   # surge: offset + 0.25 Hz
    poses[:, 2] += 0.003 * np.sin(2 * math.pi * 0.6 * t) + 0.001 * np.sin(2 * math.pi * 1.3 * t)
    poses[:, 4] += 0.05 + 0.002 * np.sin(2 * math.pi * 0.3 * t + 1.0)
    s = motion_stats(t, poses, MEAN, skip=10.0)
    assert s.std["surge"] == pytest.approx(0.004 / math.sqrt(2), rel=0.01)
    assert s.mean["surge"] == pytest.approx(0.01, abs=1e-4) and s.mean["pitch"] == pytest.approx(0.05, abs=1e-4)
    assert s.peak_hz["surge"] == pytest.approx(0.25, rel=0.01)
    assert s.peak_hz["heave"] == pytest.approx(0.6, rel=0.01)
    assert s.peak_hz["pitch"] == pytest.approx(0.3, rel=0.01)
    with pytest.raises(ValueError, match="longer than the skip"):
        motion_stats(t[:10], poses[:10], MEAN, skip=10.0)


def test_comparison_table_passes_and_fails_against_the_targets():
    t = np.arange(0, 200, 0.02)
    poses = np.tile(MEAN, (t.size, 1))
    for i, f in ((0, 0.8), (2, 0.65), (4, 0.78)):
        poses[:, i] += 0.003 * np.sin(2 * math.pi * f * t)
    ref = motion_stats(t, poses, MEAN)
    assert compare_motion(ref, t, poses, MEAN).passed()
    worse = poses.copy()
    worse[:, 4] = MEAN[4] + 1.07 * (poses[:, 4] - MEAN[4])                      # pitch std +7 %
    tab = compare_motion(ref, t, worse, MEAN)
    assert not tab.passed() and tab.std_error("pitch") == pytest.approx(0.07, abs=1e-3)
    assert abs(tab.std_error("surge")) < 1e-9
    text = "\n".join(tab.lines())
    assert "FAIL" in text and "pitch" in text
    rows = tab.rows()
    assert [r["dof"] for r in rows] == list(COMPARED_DOFS)


def test_offline_truth_is_repeatable_from_the_seed():
    cfg = replace(load_sea_config(), wave_components=60, wave_ramp_time=30.0)
    a = OfflineTruth(cfg).run(15.0)
    b = OfflineTruth(cfg).run(15.0)
    c = OfflineTruth(replace(cfg, wave_seed=cfg.wave_seed + 1)).run(15.0)
    assert np.array_equal(a.tcp, b.tcp) and np.array_equal(a.x_full, b.x_full)
    assert not np.allclose(a.tcp[:, 2], c.tcp[:, 2])
    # the thrust pushes the floater downwind and pitches it (full scale)
    assert a.x_full[-1, 0] > 1.0 and a.x_full[-1, 4] > math.radians(1.0)


def test_cli_offline_prints_statistics_and_compares_a_csv(tmp_path, capsys):
    out_json = tmp_path / "offline.json"
    code = sea_model_main(["--offline", "--duration", "30", "--skip", "10", "--set", "waves.components=60",
                           "--json", str(out_json)])
    assert code == 0
    text = capsys.readouterr().out
    assert "offline truth" in text and "surge" in text and "peak" in text
    data = json.loads(out_json.read_text())
    assert set(data["offline"]["std"]) == set(COMPARED_DOFS)
    # a "HIL session" that is the offline truth itself passes the comparison
    res = OfflineTruth(load_sea_config("sea_model.yaml", {"waves.components": 60})).run(30.0)
    csv = tmp_path / "hil.csv"
    np.savetxt(csv, np.column_stack([res.t, res.tcp]), delimiter=",")
    code = sea_model_main(["--offline", "--duration", "30", "--skip", "10", "--set", "waves.components=60",
                           "--compare", str(csv)])
    text = capsys.readouterr().out
    assert code == 0 and "PASS" in text
    assert sea_model_main(["--offline", "--set", "waves.kind=tsunami"]) == 2


def test_hil_loop_reproduces_the_offline_truth():
    """The default configuration in the numpy HIL loop (stand-in rig at the rig's timing, measured compensation
    timing and prediction, balance noise) against the offline truth: surge, heave and pitch std within 5 %, spectral
    peaks within 2 %, mean offsets within 5 % (120 s, statistics after 40 s)."""
    robot = load_robot()
    cfg = replace(load_sea_config(), points=2, horizon=0.02)
    off = OfflineTruth(cfg).run(120.0).stats(skip=40.0)
    sea = SeaModel(cfg)
    rec = HilLoopSim(sea, robot, balance_noise=(0.02, 0.02), seed=1).run(120.0)
    tab = compare_motion(off, rec.t, rec.rig_pose, rec.mean_pose, skip=40.0)
    print("\n".join(tab.lines()))
    assert tab.passed()
    for d in ("surge", "pitch"):
        assert rec.stats(skip=40.0).mean[d] == pytest.approx(off.mean[d], rel=0.05)
    assert sea.mode == "running" and sea.supervisor.state == "watching"
