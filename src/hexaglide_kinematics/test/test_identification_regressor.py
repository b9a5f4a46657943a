"""The identification regressor (identification/regressor.py) against the full model it linearises, and the
Fourier-series excitation design (identification/excitation.py)."""
import numpy as np
import pytest

from hexaglide_kinematics import load_robot
from hexaglide_kinematics.identification import (N_PARAMS, Regressor, drive_regressor, payload_from_pi,
                                                 pi_from_body)
from hexaglide_kinematics.identification.excitation import (ExcitationDesigner, FourierTrajectory,
                                                            platform_state, scaled_condition)

ROBOT = load_robot()
REG = Regressor(ROBOT)


def states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    pose = ROBOT.home_pose + rng.uniform(-1, 1, (n, 6)) * np.array([0.15, 0.15, 0.08, 0.12, 0.12, 0.15])
    return pose, rng.normal(size=(n, 6)) * 0.8, rng.normal(size=(n, 6)) * 4.0


def other_payload():
    """A payload unlike the config's: 14 kg, COM off every axis, a full (non-diagonal) inertia tensor."""
    rot = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))[0]
    return 14.0, np.array([0.04, -0.03, 0.9]), rot @ np.diag([2.0, 1.6, 0.7]) @ rot.T


@pytest.mark.parametrize("seed", [0, 1])
def test_slider_forces_are_tau_known_plus_y_pi_with_the_payload_on_and_off(seed):
    """Y pi reproduces inverse_dynamics (full model) with the config's payload, another payload and none: 1e-9 N."""
    pose, twist, accel = states(400, seed)
    tau_known, Y = REG.forces(pose, twist, accel)
    assert Y.shape == (400, 6, N_PARAMS)
    pi = np.zeros(N_PARAMS)
    assert np.abs(tau_known + Y @ pi - ROBOT.without_payload().inverse_dynamics(pose, twist, accel)).max() < 1e-9
    pi[:10] = REG.payload_pi()
    assert np.abs(tau_known + Y @ pi - ROBOT.inverse_dynamics(pose, twist, accel)).max() < 1e-9
    from dataclasses import replace
    from hexaglide_kinematics.model import RigidBody
    m, c, inertia = other_payload()
    heavy = replace(ROBOT, payload=RigidBody("other", m, c, inertia))
    pi[:10] = pi_from_body(m, c, inertia)
    assert np.abs(tau_known + Y @ pi - heavy.inverse_dynamics(pose, twist, accel)).max() < 1e-9


@pytest.mark.parametrize("frame", ["base", "platform"])
def test_balance_wrench_is_y_b_pi_in_both_frames(frame):
    pose, twist, accel = states(300, 7)
    Yb = REG.balance(pose, twist, accel, frame)
    pi = np.zeros(N_PARAMS)
    pi[:10] = REG.payload_pi()
    pi[10:] = 99.0                                   # the drives do not enter the balance
    assert np.abs(Yb @ pi - ROBOT.balance_wrench(pose, twist, accel, frame=frame)).max() < 1e-9
    assert np.abs(REG.balance(pose, twist, accel, frame)[..., 10:]).max() == 0.0


def test_drive_columns_are_armature_viscous_and_coulomb_per_slider():
    rng = np.random.default_rng(3)
    lamd, lamdd = rng.normal(size=(50, 6)), rng.normal(size=(50, 6))
    ma, cv, fc = rng.uniform(1, 9, 6), rng.uniform(10, 60, 6), rng.uniform(5, 40, 6)
    Y = drive_regressor(lamd, lamdd)
    np.testing.assert_allclose(Y @ np.concatenate([ma, cv, fc]), ma * lamdd + cv * lamd + fc * np.sign(lamd),
                               rtol=0, atol=1e-12)
    Ys = drive_regressor(lamd, lamdd, coulomb_velocity=0.005)
    np.testing.assert_allclose(Ys[..., 12:] @ fc, fc * np.tanh(lamd / 0.005), atol=1e-12)


def test_inertial_parameters_round_trip():
    m, c, inertia = other_payload()
    m2, c2, i2 = payload_from_pi(pi_from_body(m, c, inertia))
    assert m2 == pytest.approx(m)
    np.testing.assert_allclose(c2, c, atol=1e-14)
    np.testing.assert_allclose(i2, inertia, atol=1e-12)


def test_fourier_trajectory_is_periodic_starts_at_zero_and_its_derivatives_are_exact():
    rng = np.random.default_rng(2)
    harm = FourierTrajectory.interleaved(2)
    tr = FourierTrajectory(8.0, rng.normal(size=harm.shape) * 0.02, rng.normal(size=harm.shape) * 0.02, harm)
    t = np.linspace(0.0, 8.0, 81)
    d, dd, ddd = tr.euler(t)
    np.testing.assert_allclose(d[0], 0.0, atol=1e-15)
    np.testing.assert_allclose(d[-1], d[0], atol=1e-12)
    h = 1e-5
    np.testing.assert_allclose((tr.euler(t + h)[0] - tr.euler(t - h)[0]) / (2 * h), dd, atol=1e-7)
    np.testing.assert_allclose((tr.euler(t + h)[1] - tr.euler(t - h)[1]) / (2 * h), ddd, atol=1e-6)


@pytest.mark.timeout(120)
def test_excitation_design_is_repeatable_inside_the_limits_and_well_conditioned():
    designer = ExcitationDesigner(ROBOT, samples=120)
    a = designer.design(seed=4, candidates=3, refinements=2)
    b = designer.design(seed=4, candidates=3, refinements=2)
    np.testing.assert_array_equal(a.trajectory.a, b.trajectory.a)
    assert a.condition == b.condition
    assert max(a.limit_ratio.values()) <= 1.0
    assert 1.0 < a.condition < 20.0
    pose, _, _ = platform_state(a.base_pose, a.trajectory, np.linspace(0, a.trajectory.period, 400))
    assert bool(np.all(ROBOT.check(pose).ok))
    # the excitation conditions the regressor far better than a single-axis motion does
    one = FourierTrajectory(10.0, np.zeros((6, 1)), np.zeros((6, 1)), FourierTrajectory.interleaved(1))
    one.a[0, 0] = 0.1
    assert scaled_condition(designer.stacked(one)) > 10 * a.condition
