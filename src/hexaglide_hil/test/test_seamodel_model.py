"""SeaModel (no ROS): Froude/TCP mapping, waves, prediction, clamping, safe stop, lag estimate, inertial
compensation of the balance, and the closed HIL loop with an explicitly simulated loop delay."""
import math

import numpy as np
import pytest

from hexaglide_drivers.aero_model import RotorThrustModel
from hexaglide_hil.sea.floater import load_floater
from hexaglide_hil.sea.inertial_compensation import InertialCompensator, StateHistory
from hexaglide_hil.sea.sea_model import LagEstimator, SeaModel, SeaModelConfig, floater_to_tcp
from hexaglide_kinematics import load_robot
from hexaglide_kinematics.configio import ConfigError

MEAN = np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def oc4():
    return load_floater()


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def test_froude_tcp_mapping():
    n = 75.0
    x = np.array([7.5, -1.5, 1.5, 0.01, 0.05, -0.02])
    v = np.array([0.866, 0.0, 0.3, 0.0, 0.01, 0.0])
    a = np.array([0.2, 0.0, -0.1, 0.0, 0.002, 0.0])
    pose, twist, acc = floater_to_tcp(x, v, a, n, MEAN)
    assert np.allclose(pose[:3], MEAN[:3] + x[:3] / n)
    assert np.allclose(pose[3:], x[3:])                       # rotations equal
    assert np.allclose(twist[:3], v[:3] / math.sqrt(n))       # velocity x n^-1/2
    assert np.allclose(acc[:3], a[:3])                        # acceleration x 1
    assert twist[4] == pytest.approx(0.01 * math.sqrt(n), rel=2e-3)   # angular rate x n^1/2 (small angles)
    assert acc[4] == pytest.approx(0.002 * n, rel=2e-3)               # angular acceleration x n


def test_config_from_mapping_validates():
    cfg = SeaModelConfig.from_mapping({"waves": {"kind": "regular", "height": 2.0}, "prediction.points": 3})
    assert cfg.wave_kind == "regular" and cfg.wave_height == 2.0 and cfg.points == 3
    with pytest.raises(ConfigError, match="rate: expected a number >= 200"):
        SeaModelConfig.from_mapping({"rate": 100.0})
    with pytest.raises(ConfigError, match="waves.kind"):
        SeaModelConfig.from_mapping({"waves": {"kind": "tsunami"}})
    with pytest.raises(ConfigError, match="limits.max_offset"):
        SeaModelConfig.from_mapping({"limits": {"max_offset": [0.1, 0.1, 0.1, 0.1, 0.1, -1.0]}})


def test_regular_wave_excitation_and_model_scale_response(oc4):
    cfg = SeaModelConfig(wave_kind="regular", wave_height=2.0, wave_period=12.0, wave_ramp_time=0.0,
                         aero_enabled=False, radiation=True)
    sea = SeaModel(cfg, floater=oc4)
    w = 2 * math.pi / 12.0
    x = oc4.excitation_at([w])[:, 0]
    for tf in (0.0, 3.0, 7.7):
        assert np.allclose(sea.excitation(tf), (x * 1.0 * np.exp(1j * w * tf)).real, rtol=1e-9, atol=1e-3)
    # model time runs n^-1/2 of full-scale time
    sea.advance_to(1.0)
    assert sea.t_full == pytest.approx(sea.t * math.sqrt(75.0))
    assert sea.steps == 200


def test_prediction_equals_stepping_ahead(oc4):
    cfg = SeaModelConfig(wave_kind="jonswap", wave_ramp_time=0.0, aero_ramp_time=0.0, points=4, horizon=0.03,
                         delay_mode="fixed", delay_fixed=0.02)
    sea = SeaModel(cfg, floater=oc4)
    sea.set_aero(np.array([2.0, 0.0, 0.0, 0.0, 3.4, 0.0]), t=0.0)
    sea.aero_t = 1e9   # never stale in this test
    sea.advance_to(3.0)
    times = sea.t + np.array([0.0, 0.02, 0.0375, 0.05])
    pred = sea.predict_states(times)
    # step a copy of the model forward with the same inputs
    st = sea.model.state.copy()
    got = {0: st.copy()}
    dtf = cfg.dt_full
    aero = sea.aero_full()
    for k in range(10):
        st = sea.model.step_state(st, sea.excitation(sea.t_full + (k + 0.5) * dtf) + aero)
        got[k + 1] = st.copy()
    assert np.allclose(pred[0], got[0])
    assert np.allclose(pred[1], got[4])
    assert np.allclose(pred[3], got[10])
    assert np.allclose(pred[2], 0.5 * (got[7] + got[8]))
    batch = sea.setpoints()
    assert batch.delay == pytest.approx(0.02) and batch.poses.shape == (4, 6)
    assert np.allclose(batch.t_offsets, [0.0, 0.01, 0.02, 0.03])


def test_clamped_to_workspace_with_reason(oc4, robot):
    cfg = SeaModelConfig(wave_kind="regular", wave_height=40.0, wave_period=16.0, wave_ramp_time=20.0,
                         aero_enabled=False, max_offset=np.array([0.05, 0.05, 0.02, 0.05, 0.05, 0.05]),
                         divergence_factor=1e6)
    sea = SeaModel(cfg, floater=oc4, workspace_check=lambda p: robot.check(p).ok)
    reasons = set()
    for i in range(300):
        sea.advance_to(sea.t + 0.05)
        b = sea.setpoints()
        assert np.all(np.abs(b.poses - MEAN) <= cfg.max_offset + 1e-12)
        if b.clamped:
            reasons.add(b.clamp_reason)
    assert any("max_offset" in r for r in reasons)
    assert robot.check(b.poses[0]).ok


def test_divergence_triggers_hold_and_ramp_to_mean(oc4):
    # an unstable floater (negative heave stiffness) must diverge and be stopped
    bad = oc4.with_changes(hydrostatic=oc4.hydrostatic - np.diag([0, 0, 2.0e7, 0, 0, 0]))
    cfg = SeaModelConfig(wave_kind="regular", wave_height=1.0, wave_period=10.0, wave_ramp_time=0.0,
                         aero_enabled=False, safe_stop_hold=0.2, safe_stop_time=1.0)
    sea = SeaModel(cfg, floater=bad)
    modes = []
    poses = []
    for i in range(2000):
        sea.advance_to(sea.t + 0.01)
        b = sea.setpoints()
        modes.append(b.mode)
        poses.append(b.poses[0].copy())
        if b.mode == "stopped":
            break
    assert "safe_stop" in modes and modes[-1] == "stopped"
    assert "diverged" in sea.diverged_reason
    poses = np.array(poses)
    assert np.allclose(poses[-1], MEAN)
    # the stop ramp is continuous (no jumps bigger than what the setpoint moved before the stop)
    i0 = modes.index("safe_stop")
    steps = np.abs(np.diff(poses[i0:], axis=0)).max(axis=0)
    assert np.all(steps[:3] < 0.01)
    assert np.all(np.abs(poses - MEAN)[:, :3].max(axis=0) <= 2 * cfg.max_offset[:3] + 1e-9)


def test_bad_aero_input_is_rejected_and_stale_input_times_out(oc4):
    cfg = SeaModelConfig(wave_kind="none", aero_ramp_time=0.0, aero_timeout=0.1)
    sea = SeaModel(cfg, floater=oc4)
    assert not sea.set_aero(np.array([np.nan, 0, 0, 0, 0, 0]))
    assert not sea.set_aero(np.zeros(5))
    assert sea.set_aero(np.array([1.0, 0, 0, 0, 0, 0]), t=0.0)
    assert sea.aero_full()[0] == pytest.approx(75.0 ** 3)
    sea.advance_to(0.2)
    assert np.all(sea.aero_full() == 0.0) and sea.aero_stale


def test_lag_estimator_finds_the_delay():
    est = LagEstimator(max_lag=0.1, window=3.0)
    rng = np.random.default_rng(0)
    lag = 0.037
    for i in range(800):
        t = i * 0.005
        p = np.array([0.1 * math.sin(2.0 * t) + 0.02 * math.sin(7.0 * t), 0, 0.98, 0, 0.05 * math.sin(3 * t), 0])
        est.add_setpoint(t, p)
        tm = t + lag
        pm = np.array([0.1 * math.sin(2.0 * t) + 0.02 * math.sin(7.0 * t), 0, 0.98, 0, 0.05 * math.sin(3 * t), 0])
        est.add_measurement(tm, pm + rng.normal(0, 1e-4, 6))
    assert est.update() == pytest.approx(lag, abs=0.002)


def test_state_history_interpolates():
    h = StateHistory(span=1.0)
    h.add(0.0, np.zeros(6), np.zeros(6), np.zeros(6))
    h.add(0.1, np.ones(6), 2 * np.ones(6), 3 * np.ones(6))
    h.add(0.05, 9 * np.ones(6), np.zeros(6), np.zeros(6))   # time going backwards: ignored
    p, tw, a = h.at(0.025)
    assert np.allclose(p, 0.25) and np.allclose(tw, 0.5) and np.allclose(a, 0.75)
    assert h.at(0.5, tolerance=0.05) is None


def test_inertial_compensation_removes_95_percent_in_a_motion_only_run(oc4, robot):
    """No wind: the balance sees only the payload's inertia and weight; compensation with the commanded state
    (which the rig follows with a 4 ms tracking lag) removes >= 95 % of the signal's dynamic part."""
    cfg = SeaModelConfig(wave_kind="jonswap", wave_hs=6.0, wave_tp=10.0, wave_ramp_time=20.0, aero_enabled=False,
                         delay_mode="off", points=1)
    sea = SeaModel(cfg, floater=oc4)
    poses, twists, accels = [], [], []
    for i in range(3000):                 # 15 s model scale at 200 Hz
        sea.step()
        b = sea.setpoints()
        poses.append(b.poses[0])
        twists.append(b.twists[0])
        accels.append(b.accels[0])
    cmd = np.array(poses), np.array(twists), np.array(accels)
    lag = 4e-3 / cfg.dt                  # actual motion = command delayed by 4 ms (0.8 samples), interpolated
    t = np.arange(len(poses))
    act = tuple(np.stack([np.interp(t - lag, t, c[:, j]) for j in range(6)], axis=1) for c in cmd)
    measured = robot.balance_wrench(*act)             # what the balance measures (motion only)
    comp = InertialCompensator.from_robot(robot)
    residual = comp.compensate(measured, *cmd)
    sel = slice(1000, None)                           # after the ramp-in
    dyn = measured[sel] - measured[sel].mean(axis=0)
    for j in range(6):
        rms_sig = np.sqrt(np.mean(dyn[:, j] ** 2))
        if rms_sig < 1e-3:
            continue
        rms_res = np.sqrt(np.mean((residual[sel, j] - 0.0) ** 2))
        print(f"component {j}: dynamic signal rms {rms_sig:.4g}, residual rms {rms_res:.4g} "
              f"-> removed {100 * (1 - rms_res / rms_sig):.2f} %")
        assert rms_res <= 0.05 * rms_sig
    # and the weight (static part) is removed too
    assert np.all(np.abs(residual[sel].mean(axis=0)) < 0.05 * np.abs(measured[sel].mean(axis=0)).max())


def _closed_loop(oc4, robot, loop_delay: float, delay_mode: str, t_end: float = 20.0, seed: int = 3):
    """The HIL loop in numpy: sea model (200 Hz steps) -> setpoint at 100 Hz -> rig (pure delay) -> payload
    (thrust model + inertia) -> balance at 100 Hz -> inertial compensation (commanded = the delayed setpoint the rig
    executes) -> sea model."""
    cfg = SeaModelConfig(wave_kind="jonswap", wave_hs=4.0, wave_tp=10.0, wave_seed=seed, wave_components=60,
                         wave_ramp_time=60.0, aero_ramp_time=5.0, points=1, horizon=0.0, delay_mode=delay_mode,
                         delay_fixed=0.0, delay_max=0.2, divergence_factor=1e3)
    sea = SeaModel(cfg, floater=oc4)
    aero = RotorThrustModel.from_params({"gust_amplitude": 0.15, "gust_frequency": 0.3})
    comp = InertialCompensator.from_robot(robot)
    lagest = LagEstimator(max_lag=0.2, window=4.0, step=0.002)
    period = 2 * cfg.dt
    d_samples = int(round(loop_delay / period))
    hist: list = []
    out = []
    for i in range(int(t_end / period)):
        b = sea.setpoints()
        hist.append((b.poses[0].copy(), b.twists[0].copy(), b.accels[0].copy()))
        lagest.add_setpoint(sea.t, b.poses[0])
        pose, twist, acc = hist[max(0, len(hist) - 1 - d_samples)]      # what the rig does now
        lagest.add_measurement(sea.t, pose)
        w_bal = robot.balance_wrench(pose, twist, acc, aero_wrench=aero.wrench(pose, twist, sea.t))
        sea.set_aero(comp.compensate(w_bal, pose, twist, acc), t=sea.t)
        if delay_mode == "auto" and i % 100 == 99:
            lag = lagest.update()
            if lag is not None:
                sea.delay = lag
        sea.step()
        sea.step()
        out.append(sea.model.x.copy())
    return np.array(out), sea


def test_closed_loop_stable_with_loop_delay_and_twice_it(oc4, robot):
    """Loop delay 30 ms (model scale; ASSUMED value for the controller cycle + drives; the full-loop test in
    tests/test_sea_model_loop.py measures the real one) and 60 ms, delay compensation on (auto: measured lag);
    60 ms without compensation for comparison."""
    ref, _ = _closed_loop(oc4, robot, 0.0, "off")
    res = {}
    for delay, mode in ((0.03, "auto"), (0.06, "auto"), (0.06, "off")):
        x, sea = _closed_loop(oc4, robot, delay, mode)
        assert sea.mode == "running" and np.all(np.isfinite(x))
        sel = slice(len(x) // 2, None)
        err = {d: float(np.sqrt(np.mean((x[sel, d] - ref[sel, d]) ** 2)) / np.std(ref[sel, d])) for d in (0, 2, 4)}
        res[(delay, mode)] = (err, sea.delay)
        print(f"delay {delay * 1e3:.0f} ms, compensation {mode}: estimated {sea.delay * 1e3:.1f} ms, "
              f"normalized RMS deviation from the no-delay loop: surge {err[0]:.4f} heave {err[2]:.4f} "
              f"pitch {err[4]:.4f}")
        # bounded: never beyond 1.5 x the no-delay loop's excursion
        for d in (0, 2, 4):
            span = np.max(np.abs(ref[:, d] - ref[:, d].mean()))
            assert np.max(np.abs(x[:, d] - ref[:, d].mean())) < 1.5 * span + 1e-9
    for delay in (0.03, 0.06):
        err_c, est = res[(delay, "auto")]
        assert est == pytest.approx(delay, abs=0.006)
        assert max(err_c.values()) < 0.05           # the compensated loop follows the no-delay loop closely
    assert res[(0.06, "auto")][0][4] < res[(0.06, "off")][0][4]   # and better than without compensation


def test_published_twist_and_accel_are_derivatives_of_the_pose(oc4):
    cfg = SeaModelConfig(wave_kind="jonswap", wave_hs=6.0, wave_ramp_time=0.0, aero_enabled=False)
    sea = SeaModel(cfg, floater=oc4)
    sea.advance_to(2.0)
    h = cfg.dt
    times = sea.t + np.arange(0, 12) * h
    pose, twist, acc = sea.tcp_at(times)
    dp = (pose[2:, :3] - pose[:-2, :3]) / (2 * h)
    assert np.allclose(dp, twist[1:-1, :3], rtol=2e-3, atol=2e-3 * np.abs(twist[:, :3]).max())
    dv = (twist[2:] - twist[:-2]) / (2 * h)
    assert np.allclose(dv, acc[1:-1], rtol=2e-2, atol=2e-2 * np.abs(acc).max())


def test_per_step_phasor_recurrence_matches_exact_excitation(oc4):
    sea = SeaModel(SeaModelConfig(wave_kind="jonswap", wave_ramp_time=0.0), floater=oc4)
    dtf = sea.cfg.dt_full
    t0 = 12.3
    seq = np.array([sea.wave.step(float(t0 + k * dtf)) for k in range(5000)])
    ref = sea.excitation(t0 + np.arange(5000) * dtf)
    assert np.abs(seq - ref).max() <= 1e-9 * np.abs(ref).max()


def test_aero_low_pass_filter_unit_gain_and_attenuation(oc4):
    cfg = SeaModelConfig(wave_kind="none", aero_ramp_time=0.0, aero_filter_hz=8.0)
    sea = SeaModel(cfg, floater=oc4)
    assert sea.filter_delay == pytest.approx(math.sqrt(2) / (2 * math.pi * 8.0))
    sea.aero_t = 1e12
    # steady input: passes unchanged from the first sample (filter starts at steady state)
    sea.aero_model = np.array([1.0, 0, 0, 0, 2.0, 0])
    for _ in range(5):
        sea.step()
    assert np.allclose(sea.aero_filtered, sea.aero_model)
    # an input alternating at the model Nyquist rate is attenuated below 1 %
    out = []
    for i in range(200):
        sea.aero_model = np.array([1.0 + (-1) ** i, 0, 0, 0, 2.0, 0])
        sea.step()
        out.append(sea.aero_filtered[0])
    assert np.ptp(out[-50:]) < 0.02 and np.mean(out[-50:]) == pytest.approx(1.0, abs=0.02)
    with pytest.raises(ConfigError, match="aero.filter_hz"):
        SeaModel(SeaModelConfig(wave_kind="none", aero_filter_hz=150.0), floater=oc4)


def test_inertial_loop_gain_of_the_rig_payload(oc4, robot):
    from hexaglide_hil.sea.inertial_compensation import inertial_loop_gain, payload_mass_matrix
    mp = payload_mass_matrix(robot.balance_wrench, robot.home_pose)
    assert mp[0, 0] == pytest.approx(10.0) and mp[4, 4] > 15.0          # 7 kg tower + 3 kg disk (Table 4-5)
    g = inertial_loop_gain(mp, oc4.inertia_total, 75.0)
    print(f"inertial loop gain at 1:75: {g:.3f}")
    assert 2.0 < g < 3.0
    # a lighter payload (a tenth) would be benign
    assert inertial_loop_gain(mp / 10.0, oc4.inertia_total, 75.0) < 1.0
