"""Inertial compensation with an identified payload overlay, and the measured balance timing (no ROS)."""

import numpy as np
import pytest

from hexaglide_drivers.aero_model import RotorThrustModel
from hexaglide_hil.sea.inertial_compensation import (InertialCompensator, RigidPayload, WrenchTimingEstimator,
                                                     load_payload_overlay, payload_mass_matrix)
from hexaglide_hil.sea.sea_model import SeaModel, SeaModelConfig
from hexaglide_kinematics import load_robot
from hexaglide_kinematics.configio import ConfigError


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    pose = np.column_stack([rng.normal(0, 0.1, (n, 3)) + [0, 0, 0.98], rng.normal(0, 0.2, (n, 3))])
    return pose, rng.normal(0, 1.0, (n, 6)), rng.normal(0, 3.0, (n, 6))


def test_rigid_payload_from_robot_reproduces_balance_wrench(robot):
    p = RigidPayload.from_robot(robot)
    print("robot config payload:", p.describe())
    assert p.mass == pytest.approx(10.0)                 # Table 4-5: 7 kg tower + 3 kg disk
    assert p.com[0] == pytest.approx(-0.03) and p.com[2] == pytest.approx(1.105)
    pose, tw, ac = _random_states(200)
    ref = robot.balance_wrench(pose, tw, ac)
    assert np.abs(p.balance_wrench(pose, tw, ac) - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
    assert np.allclose(p.mass_matrix(), payload_mass_matrix(robot.balance_wrench, robot.home_pose), atol=1e-9)
    # scaled: every inertial parameter x 1.2 -> the wrench x 1.2 (weight included)
    assert np.allclose(p.scaled(1.2).balance_wrench(pose, tw, ac), 1.2 * ref, rtol=1e-9, atol=1e-9)


def _write(tmp_path, text, name="payload.yaml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


def test_payload_overlay_layouts_agree_and_drive_the_compensation(robot, tmp_path):
    p = RigidPayload.from_robot(robot)
    i = p.inertia.tolist()
    c = p.com.tolist()
    com_form = _write(tmp_path, f"""
payload:   # identified (hexaglide_hil identify)
  mass: {p.mass!r}
  com: [{c[0]!r}, {c[1]!r}, {c[2]!r}]
  inertia: [{i[0][0]!r}, {i[1][1]!r}, {i[2][2]!r}, {i[0][1]!r}, {i[0][2]!r}, {i[1][2]!r}]
""", "a.yaml")
    it = (p.inertia + p.mass * (p.com @ p.com * np.eye(3) - np.outer(p.com, p.com))).tolist()
    mc = (p.mass * p.com).tolist()
    pi_form = _write(tmp_path, f"""
identified_payload:
  pi: [{p.mass!r}, {mc[0]!r}, {mc[1]!r}, {mc[2]!r}, {it[0][0]!r}, {it[0][1]!r}, {it[0][2]!r}, {it[1][1]!r}, {it[1][2]!r}, {it[2][2]!r}]
""", "b.yaml")
    pose, tw, ac = _random_states(50, seed=1)
    ref = robot.balance_wrench(pose, tw, ac)
    for f in (com_form, pi_form):
        q = load_payload_overlay(f, gravity=p.gravity)
        assert q.source.startswith("overlay")
        assert np.allclose(q.balance_wrench(pose, tw, ac), ref, rtol=1e-9, atol=1e-8)
    # an overlay 20 % heavier leaves 20 % of the inertial + weight wrench in the compensated signal
    hi = (1.2 * p.inertia).tolist()
    heavy = _write(tmp_path, f"""
payload: {{mass: {1.2 * p.mass!r}, com: [{c[0]!r}, {c[1]!r}, {c[2]!r}], inertia: {hi!r}}}
""", "c.yaml")
    comp = InertialCompensator.from_payload(load_payload_overlay(heavy, gravity=p.gravity))
    assert np.allclose(comp.compensate(ref, pose, tw, ac), -0.2 * ref, rtol=1e-9, atol=1e-8)


@pytest.mark.parametrize("body, key", [
    ("payload: {mass: -1.0, com: [0, 0, 1], inertia: [1, 1, 1, 0, 0, 0]}", "payload.mass"),
    ("payload: {mass: 10.0, com: [0, 0], inertia: [1, 1, 1, 0, 0, 0]}", "payload.com"),
    ("payload: {mass: 10.0, com: [0, 0, 1], inertia: [1, 1, 5, 0, 0, 0]}", "payload.inertia"),   # triangle
    ("payload: {mass: 10.0, com: [0, 0, 1], inertia: [1, 1, 1, 2, 0, 0]}", "payload.inertia"),   # not PD
    ("payload: {com: [0, 0, 1], inertia: [1, 1, 1, 0, 0, 0]}", "payload.mass"),
    ("something_else: {}", "payload"),
])
def test_payload_overlay_errors_name_the_key(tmp_path, body, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_payload_overlay(_write(tmp_path, body))


def test_wrench_timing_estimator_measures_the_balance_lag(robot):
    """A balance that measures the payload 7.3 ms behind the command stream, plus the rotor thrust (which depends on
    the velocity and acts along the pitched rotor axis), plus noise: the estimate is within 0.5 ms."""
    cfg = SeaModelConfig(wave_kind="jonswap", wave_hs=4.0, wave_ramp_time=0.0, aero_enabled=False, delay_mode="off",
                         points=1, supervisor=SeaModelConfig().supervisor.__class__(enabled=False))
    sea = SeaModel(cfg)
    payload = RigidPayload.from_robot(robot)
    aero = RotorThrustModel.from_params({"gust_amplitude": 0.2, "gust_frequency": 0.4})
    est = WrenchTimingEstimator(payload.balance_wrench)
    rng = np.random.default_rng(4)
    lag = 0.0073
    hist_t, hist_s = [], []
    for k in range(1200):                 # 6 s at 200 Hz; commands at 50 Hz, balance at 100 Hz
        sea.step()
        b = sea.setpoints()
        pose = b.poses[0] + np.array([0, 0, 0, 0, 0.1, 0])          # pitched by the mean thrust
        hist_t.append(sea.t)
        hist_s.append(np.concatenate([pose, b.twists[0], b.accels[0]]))
        if k % 4 == 0:
            est.add_reference(sea.t, pose, b.twists[0], b.accels[0])
        if k % 2 == 0 and sea.t > lag + 0.01:
            s = np.array([np.interp(sea.t - lag, hist_t, np.array(hist_s)[:, j]) for j in range(18)])
            w = payload.balance_wrench(s[0:6], s[6:12], s[12:18]) + aero.wrench(s[0:6], s[6:12], sea.t)
            est.add_wrench(sea.t, w + rng.normal(0, 0.02, 6))
    got = est.update()
    print(f"balance timing: true {1e3 * lag:.2f} ms, estimated {1e3 * got:.2f} ms (residual {est.residual:.4f}, "
          f"channels {est.used_channels})")
    assert got == pytest.approx(lag, abs=5e-4)


def test_wrench_timing_estimator_keeps_its_value_without_motion(robot):
    payload = RigidPayload.from_robot(robot)
    est = WrenchTimingEstimator(payload.balance_wrench)
    z = np.zeros(6)
    pose = np.array([0, 0, 0.98, 0, 0, 0])
    for k in range(400):
        t = k * 0.01
        est.add_reference(t, pose, z, z)
        est.add_wrench(t, payload.balance_wrench(pose, z, z))
    assert est.update() is None            # at rest nothing determines the lag
    est.lag = 0.004
    assert est.update() == 0.004
