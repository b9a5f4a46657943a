"""hexaglide_hil.sea setpoint sources (setpoint_sources, wave_source, csv_source, feasibility): RAO application,
ramps, Froude scaling, lever arm, CSV playback, refusal."""
import math
from dataclasses import replace

import numpy as np
import pytest

from hexaglide_kinematics import load_robot
from hexaglide_kinematics.configio import ConfigError
from hexaglide_hil.sea import waves
from hexaglide_hil.sea.motion_laws import thesis_law
from hexaglide_hil.sea.csv_source import CsvSource, savgol_derivatives
from hexaglide_hil.sea.feasibility import MotionRefused, check_feasibility, ensure_feasible
from hexaglide_hil.sea.setpoint_sources import MotionLawSource, build_source
from hexaglide_hil.sea.wave_source import RAOTable, WaveMotionSource, jonswap_source, regular_wave_source


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def spar():
    return RAOTable.load("raos/spar_oc3_illustrative.yaml")


def _table(amp6, ph6, f=(0.0, 0.05, 0.1, 0.2, 1.0)):
    f = np.asarray(f, float)
    return RAOTable("test", f, np.tile(np.asarray(amp6, float)[:, None], (1, f.size)),
                    np.tile(np.asarray(ph6, float)[:, None], (1, f.size)))


def _fd(src, t, h=1e-5):
    p1, v1, _ = src.sample(t + h)
    p0, v0, _ = src.sample(t - h)
    return (p1 - p0) / (2 * h), (v1 - v0) / (2 * h)


# ------------------------------------------------------------------------------------------ RAO application
def test_rao_on_a_single_component_with_froude_scaling():
    H, T, n = 4.0, 10.0, 25.0
    amp = np.array([0.8, 0.3, 1.1, 0.01, 0.02, 0.005])      # m/m, rad/m
    ph = np.array([-1.5, 0.2, 0.0, 0.7, 1.6, -2.0])
    base = np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0])
    src = regular_wave_source(H, T, _table(amp, ph), n, base, duration=30.0, phase=0.4)
    t = np.linspace(0, 30, 301)
    pose, _, _ = src.sample(t)
    wm = 2 * math.pi / T * math.sqrt(n)                      # model-scale frequency
    unit = np.array([1 / n] * 3 + [1.0] * 3)                 # translations / n, angles unchanged
    expect = base + (H / 2) * amp * unit * np.cos(np.multiply.outer(t, np.full(6, wm)) + 0.4 + ph)
    np.testing.assert_allclose(pose, expect, atol=1e-12)
    # the model period is T / sqrt(n)
    assert 2 * math.pi / src.omega[0] == pytest.approx(T / math.sqrt(n))


def test_rao_interpolates_linearly_in_frequency():
    f = np.array([0.0, 0.1, 0.2])
    amp = np.zeros((6, 3))
    amp[2] = [1.0, 0.5, 0.1]
    ph = np.zeros((6, 3))
    ph[2] = [0.0, -1.0, -3.0]
    r = RAOTable("t", f, amp, ph)
    h = r.evaluate([0.05, 0.15, 0.3])[2]
    np.testing.assert_allclose(np.abs(h), [0.75, 0.3, 0.1])
    np.testing.assert_allclose(np.angle(h), [-0.5, -2.0, -3.0])


def test_spar_table_shape(spar):
    H = spar.evaluate(1.0 / np.array([200.0, 29.4, 20.0, 10.0, 5.0]))
    heave, pitch = np.abs(H[2]), np.abs(H[4])
    assert heave[0] == pytest.approx(1.0, abs=0.05)           # follows the wave at long periods
    assert heave[3] < 0.05                                    # falls past the heave natural period
    assert np.argmax(pitch) == 1                              # pitch peaks at its natural period
    assert np.all(np.abs(H[[1, 3, 5]]) == 0)                  # head seas: no sway, roll, yaw
    f = np.linspace(0.005, 0.5, 2000)
    assert 1 / f[np.argmax(np.abs(spar.evaluate(f)[4]))] == pytest.approx(29.4, rel=0.05)


def test_rao_file_errors_name_the_key(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("rao:\n  frequency_hz: [0.0, 0.1, 0.2]\n  heave:\n    amplitude: [1.0, 0.5]\n")
    with pytest.raises(ConfigError, match=r"rao\.heave\.amplitude"):
        RAOTable.load(p)
    p.write_text("rao:\n  frequency_hz: [0.2, 0.1]\n")
    with pytest.raises(ConfigError, match=r"rao\.frequency_hz"):
        RAOTable.load(p)


# ------------------------------------------------------------------------------------------ ramps, derivatives
def test_ramp_starts_and_ends_at_rest_and_derivatives_are_consistent(spar):
    base = np.array([0.01, 0.0, 0.97, 0.0, 0.02, 0.0])
    src = jonswap_source(8.0, 12.0, spar, 30.0, base, duration=40.0, seed=3, depth=320.0, ramp_in=4.0,
                         ramp_out=3.0, lever_arm_full=[0.0, 0.0, 10.0], n_components=150)
    for t_edge in (0.0, 40.0, -1.0, 41.0):
        p, v, a = src.sample(np.array([t_edge]))
        np.testing.assert_allclose(p[0], base, atol=1e-12)
        np.testing.assert_allclose(v[0], 0.0, atol=1e-12)
    t = np.linspace(0.5, 39.5, 61)
    pose, twist, accel = src.sample(t)
    dp, dv = _fd(src, t)
    np.testing.assert_allclose(twist[:, :3], dp[:, :3], atol=1e-7)   # v = d/dt position (incl. lever arm)
    np.testing.assert_allclose(accel, dv, atol=1e-5)                 # accel = d/dt twist (incl. omega-dot)
    assert np.max(np.abs(pose[:, 4] - base[4])) > 0.005              # it does move


def test_lever_arm_is_a_rigid_offset():
    n = 50.0
    amp = np.array([0, 0, 0, 0, 0.02, 0])                    # pure pitch, 0.02 rad/m
    base = np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0])
    r = np.array([0.0, 0.0, 10.0])                           # tower base 10 m above the RAO reference (full)
    src = regular_wave_source(10.0, 15.0, _table(amp, np.zeros(6)), n, base, 20.0, lever_arm_full=r)
    t = np.linspace(0, 20, 101)
    pose, _, _ = src.sample(t)
    pitch = pose[:, 4]
    np.testing.assert_allclose(pose[:, 0], (r[2] / n) * np.sin(pitch), atol=1e-12)
    np.testing.assert_allclose(pose[:, 2], 0.98 + (r[2] / n) * (np.cos(pitch) - 1), atol=1e-12)
    assert np.max(np.abs(pitch)) == pytest.approx(0.1, rel=1e-9)


def test_motion_law_source_with_duration_and_ramp(robot):
    src = MotionLawSource(thesis_law("law1", robot.home_pose), duration=10.0, ramp_in=2.0)
    p, v, a = src.sample(np.array([0.0, 5.0, 10.0]))
    np.testing.assert_allclose(p[[0, 2]], [robot.home_pose] * 2, atol=1e-12)
    assert p[1, 0] == pytest.approx(0.5 * math.sin(2 * math.pi * 0.7 * 5.0))
    with pytest.raises(ValueError, match="exceed the duration"):
        MotionLawSource(thesis_law("law1", robot.home_pose), duration=3.0, ramp_in=2.0)


def test_jonswap_source_statistics_and_components():
    unit = RAOTable.unit()
    hs, tp = 4.0, 9.0
    src = jonswap_source(hs, tp, unit, 1.0, np.zeros(6), duration=1800.0, seed=11, depth=None)
    c = src.components
    assert 1 / c.df[0] >= 1800.0                       # envelope does not repeat within the duration
    assert c.freq_hz.min() >= 0.5 / tp and c.freq_hz.max() <= 3.0 / tp
    pose, _, _ = src.sample(np.arange(0, 1800.0, 0.5))
    assert 4 * np.std(pose[:, 2]) == pytest.approx(hs, rel=0.06)       # one realisation: statistical
    np.testing.assert_allclose(pose[:, [0, 1, 3, 4, 5]], 0.0)
    # the heave of a unit RAO is the wave elevation itself
    np.testing.assert_allclose(pose[:200, 2], c.elevation(np.arange(0, 100.0, 0.5)), atol=1e-9)


# ------------------------------------------------------------------------------------------ CSV playback
def _write_csv(path, t, cols, header):
    with open(path, "w") as fh:
        fh.write("# motion about the home pose\n" + ",".join(header) + "\n")
        for row in np.column_stack([t, *cols]):
            fh.write(",".join(f"{v:.12g}" for v in row) + "\n")


def test_savgol_is_exact_for_cubics_including_edges():
    dt = 0.01
    t = np.arange(0, 1.0, dt)
    y = np.column_stack([1 + 2 * t - 3 * t ** 2 + 0.5 * t ** 3, np.sin(0 * t)])
    s0, s1, s2 = savgol_derivatives(y, dt, 11)
    np.testing.assert_allclose(s0[:, 0], y[:, 0], atol=1e-10)
    np.testing.assert_allclose(s1[:, 0], 2 - 6 * t + 1.5 * t ** 2, atol=1e-8)
    np.testing.assert_allclose(s2[:, 0], -6 + 3 * t, atol=1e-6)


def test_csv_playback_derivatives_by_smoothing(tmp_path):
    t = np.arange(0, 10.0 + 1e-9, 0.01)
    w = 2 * math.pi * 0.5
    x = 0.1 * np.sin(w * t)
    yaw_deg = 5.0 * np.sin(w * t)
    z = np.zeros_like(t)
    p = tmp_path / "motion.csv"
    _write_csv(p, t, [x, z, z, z, z, yaw_deg], ["t", "x", "y", "z", "roll", "pitch", "yaw"])
    base = np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0])
    src = CsvSource(p, base, angle_unit="deg", smoothing_window=0.05)
    assert src.duration == pytest.approx(10.0)
    tt = np.linspace(0.2, 9.8, 50)
    pose, twist, accel = src.sample(tt)
    np.testing.assert_allclose(pose[:, 0], 0.1 * np.sin(w * tt), atol=2e-5)
    np.testing.assert_allclose(pose[:, 5], np.radians(5.0) * np.sin(w * tt), atol=2e-5)
    np.testing.assert_allclose(twist[:, 0], 0.1 * w * np.cos(w * tt), atol=1e-3)
    np.testing.assert_allclose(twist[:, 5], np.radians(5.0) * w * np.cos(w * tt), atol=1e-3)   # omega_z = yaw rate
    np.testing.assert_allclose(accel[:, 0], -0.1 * w * w * np.sin(w * tt), atol=5e-3)


def test_csv_given_derivative_columns_and_full_scale(tmp_path):
    t = np.arange(0, 100.0 + 1e-9, 0.1)        # full scale, 100 s
    w = 2 * math.pi / 10.0
    x, dx, ddx = 5.0 * np.sin(w * t), 5.0 * w * np.cos(w * t), -5.0 * w * w * np.sin(w * t)
    z = np.zeros_like(t)
    p = tmp_path / "full.csv"
    names = ["t", "x", "y", "z", "roll", "pitch", "yaw"]
    _write_csv(p, t, [x, z, z, z, z, z, dx, z, z, z, z, z, ddx, z, z, z, z, z],
               names + ["d" + n for n in names[1:]] + ["dd" + n for n in names[1:]])
    n = 25.0
    src = CsvSource(p, np.zeros(6), scale=n)
    assert src.duration == pytest.approx(100.0 / 5.0)
    tm = np.linspace(1, 19, 20)
    pose, twist, accel = src.sample(tm)
    tf = tm * 5.0
    np.testing.assert_allclose(pose[:, 0], 5.0 / n * np.sin(w * tf), atol=2e-4)
    np.testing.assert_allclose(twist[:, 0], 5.0 * w * np.cos(w * tf) / 5.0, atol=2e-3)    # v / sqrt(n)
    np.testing.assert_allclose(accel[:, 0], -5.0 * w * w * np.sin(w * tf), atol=5e-3)    # a unchanged


def test_csv_errors(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("t,x,y,z,roll,pitch\n0,0,0,0,0,0\n1,0,0,0,0,0\n2,0,0,0,0,0\n")
    with pytest.raises(ValueError, match=r"missing column\(s\) \['yaw'\]"):
        CsvSource(p, np.zeros(6))
    p.write_text("t,x,y,z,roll,pitch,yaw\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n1,0,0,0,0,0,0\n")
    with pytest.raises(ValueError, match="increase strictly"):
        CsvSource(p, np.zeros(6))


# ------------------------------------------------------------------------------------------ refusal
def test_default_sea_state_is_feasible(robot, spar):
    src = jonswap_source(6.0, 10.0, spar, 75.0, robot.home_pose, 60.0, seed=1, depth=320.0, ramp_in=5.0,
                         lever_arm_full=[0, 0, 10.0])
    rep = ensure_feasible(robot, src)
    assert rep.ok and rep.samples == 6001 and rep.peaks["slider_velocity_ratio"] < 0.2


def test_oversized_sea_state_refused_naming_workspace_limit(robot, spar):
    # a storm sea played at 1:1 on the rig: metres of surge cannot fit
    src = jonswap_source(10.0, 14.0, spar, 1.0, robot.home_pose, 300.0, seed=1, depth=320.0, ramp_in=5.0,
                         lever_arm_full=[0, 0, 10.0])
    with pytest.raises(MotionRefused) as exc:
        ensure_feasible(robot, src)
    rep = exc.value.report
    assert not rep.ok and rep.t is not None and 0 < rep.t < 300.0
    assert rep.limit in ("stroke_low", "stroke_high", "reach", "ujoint", "platform_joint", "leg_clearance",
                         "conditioning", "slider velocity", "slider acceleration")
    assert f"t = {rep.t:.3f} s" in str(exc.value)
    assert rep.limit.split()[0] in str(exc.value)
    # everything before the reported time is feasible
    assert rep.limit in ("stroke_low", "stroke_high") and rep.dof.startswith("slider_")
    pose, _, _ = src.sample(np.arange(0.0, rep.t - 0.005, 0.01))
    assert np.all(robot.check(pose).ok)             # nothing before the reported time violates a limit


def test_resonant_regular_wave_refused(robot, spar):
    # 20 m regular wave at the pitch natural period: ~55 deg of pitch, refused during the ramp-in
    src = regular_wave_source(20.0, 29.4, spar, 75.0, robot.home_pose, 60.0, ramp_in=5.0, depth=320.0)
    rep = check_feasibility(robot, src)
    assert not rep.ok and rep.t < 5.0 and rep.dof.startswith("slider_")
    assert rep.limit in rep.message and "pitch=" in rep.message
    # the same wave with the velocity limits lifted is refused by the workspace (geometry) instead
    rep2 = check_feasibility(robot, src, velocity=1e6, acceleration=1e9)
    assert not rep2.ok and "leaves the safe workspace" in rep2.message and rep2.t >= rep.t


def test_fast_motion_law_refused_naming_the_slider_limit(robot):
    src = MotionLawSource(thesis_law("law1", robot.home_pose, frequency=2.0), duration=None, ramp_in=0.0)
    rep = check_feasibility(robot, src)
    assert not rep.ok and rep.limit in ("slider velocity", "slider acceleration")
    assert rep.dof.startswith("slider_") and rep.t == pytest.approx(0.0, abs=0.2)
    assert "limits.slider_" in rep.message and rep.dof in rep.message
    # explicit, lower velocity limit: law 1 at 0.7 Hz (~2.2 m/s at the sliders) is refused on velocity
    slow = MotionLawSource(thesis_law("law1", robot.home_pose), duration=None)
    rep2 = check_feasibility(robot, slow, velocity=1.0, fraction=1.0)
    assert rep2.limit == "slider velocity" and rep2.limit_value == pytest.approx(1.0)
    assert check_feasibility(robot, slow).ok


def test_limits_from_the_robot_model_are_used(robot):
    weak = replace(robot, v_max=np.full(6, 0.5))
    rep = check_feasibility(weak, MotionLawSource(thesis_law("mov_y", robot.home_pose), duration=None))
    assert rep.limit == "slider velocity" and rep.limit_value == pytest.approx(0.45)


# ------------------------------------------------------------------------------------------ build from config
def _spec(**kw):
    s = {"source": "jonswap", "duration": 30.0, "ramp_time": 2.0, "scale": 75.0,
         "rao": "raos/spar_oc3_illustrative.yaml", "reference_point_offset": [0, 0, 10.0],
         "jonswap": {"hs": 6.0, "tp": 10.0, "gamma": 0.0, "seed": 1, "depth": 320.0}}
    s.update(kw)
    return s


def test_build_source_kinds(robot, tmp_path):
    s = build_source(_spec(), robot)
    assert isinstance(s, WaveMotionSource) and "gamma = 2.87" in s.describe()
    s = build_source(_spec(source="regular", regular={"height": 2.0, "period": 8.0}), robot)
    assert s.components.n == 1
    s = build_source({"source": "motion_law", "motion_law": {"name": "mov_beta"}, "offset": [0, 0.1, 0, 0, 0, 0]},
                     robot)
    assert s.endless and s.base_pose[1] == pytest.approx(0.1)
    p = tmp_path / "m.csv"
    _write_csv(p, np.arange(0, 2, 0.01), [np.zeros(200)] * 6, ["t", "x", "y", "z", "roll", "pitch", "yaw"])
    s = build_source({"source": "csv", "csv": {"file": str(p)}}, robot)
    assert isinstance(s, CsvSource)


@pytest.mark.parametrize("spec,key", [
    (_spec(source="tsunami"), "source"),
    (_spec(jonswap={"tp": 10.0}), "jonswap.hs"),
    (_spec(duration=0.0), "duration"),
    (_spec(jonswap={"hs": 6.0, "tp": 10.0, "gamma": 30.0}), "jonswap.gamma"),
    (_spec(offset=[0, 0, 0]), "offset"),
    ({"source": "motion_law", "motion_law": {"name": "law9"}}, "motion_law.name"),
    ({"source": "csv", "csv": {"file": "/nonexistent.csv"}}, "csv.file"),
])
def test_build_source_errors_name_the_key(robot, spec, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        build_source(spec, robot)


def test_presets_build_and_are_feasible(robot):
    from hexaglide_kinematics.configio import load_yaml
    for name in ("jonswap_default", "jonswap_extreme_50yr", "regular_h6_t10", "thesis_law1", "csv_example"):
        data, _ = load_yaml(f"sea_states/{name}.yaml")
        if "duration" in data:
            data["duration"] = min(data["duration"], 30.0)
        src = build_source(data, robot, where=name)
        assert check_feasibility(robot, src).ok, name


def test_jerk_is_checked_too(robot):
    # mov_z at 0.7 Hz is gentle in velocity and acceleration; a low jerk limit refuses it on jerk
    weak = replace(robot, j_max=np.full(6, 5.0))
    src = MotionLawSource(thesis_law("mov_z", robot.home_pose), duration=None)
    rep = check_feasibility(weak, src)
    assert rep.limit == "slider jerk" and "limits.slider_jerk_max" in rep.message
    rep = check_feasibility(robot, src)
    assert rep.ok and 0 < rep.peaks["slider_jerk_ratio"] < 1


def test_fast_paths_equal_the_direct_evaluation(spar):
    src = jonswap_source(6.0, 10.0, spar, 75.0, np.zeros(6), 120.0, seed=2, depth=320.0, n_components=300)
    t = np.linspace(0.0, 120.0, 12001)                       # uniform: coarse x fine phasors
    E_direct = np.exp(1j * np.multiply.outer(t, src.omega))
    np.testing.assert_allclose(src._phasors(t), E_direct, atol=1e-11)
    q, qd, qdd = src._raw(t)
    ref = (E_direct @ src._coef_all).real
    np.testing.assert_allclose(np.hstack([q, qd, qdd]), ref, atol=1e-11)
    offs = np.arange(6) * 0.01                               # per-tick path (cached offset phasors)
    for t0 in (3.0, 57.123, 119.9):
        a = src._raw(t0 + offs)
        src._off = None
        b = src._raw(np.concatenate([t0 + offs, np.zeros(60)]))   # > 64 points: general path
        np.testing.assert_allclose(np.hstack(a), np.hstack(b)[:6], atol=1e-11)
