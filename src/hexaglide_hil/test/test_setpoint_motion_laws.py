"""hexaglide_hil.sea.motion_laws: thesis laws, analytic derivatives vs finite differences, omega vs dR/dt R^T."""
import math

import numpy as np
import pytest

from hexaglide_hil.sea.motion_laws import LAW_NAMES, SinusoidalMotion, euler_to_twist_accel, thesis_law

HOME = np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0])


def _R(rpy):
    a, b, g = rpy
    Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    Ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    Rz = np.array([[math.cos(g), -math.sin(g), 0], [math.sin(g), math.cos(g), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def test_law1_is_table_2_3():
    law = thesis_law("law1", HOME)
    t = np.linspace(0, 3, 301)
    pose, twist, accel = law.sample(t)
    w = 2 * math.pi * 0.7
    np.testing.assert_allclose(pose[:, 0], 0.5 * np.sin(w * t), atol=1e-15)
    np.testing.assert_allclose(pose[:, 2], 0.98)
    np.testing.assert_allclose(pose[:, [1, 3, 4, 5]], 0.0)
    np.testing.assert_allclose(twist[:, 0], 0.5 * w * np.cos(w * t), atol=1e-14)
    np.testing.assert_allclose(accel[:, 0], -0.5 * w * w * np.sin(w * t), atol=1e-13)
    assert law.period == pytest.approx(1 / 0.7)


def test_law2_reading_yaw_amplitude_15_deg():
    law = thesis_law("law2", HOME)
    t = np.array([0.25 / 0.7])          # quarter period: sin = 1
    pose, _, _ = law.sample(t)
    assert pose[0, 1] == pytest.approx(0.3)
    assert pose[0, 5] == pytest.approx(math.radians(15))
    alt = thesis_law("law2_constant_yaw", HOME)
    p0, _, _ = alt.sample(np.array([0.0]))
    assert p0[0, 5] == pytest.approx(math.radians(15)) and p0[0, 1] == pytest.approx(0.0)


@pytest.mark.parametrize("name,axis,amp", [("mov_x", 0, 0.5), ("mov_y", 1, 0.3), ("mov_z", 2, 0.25),
                                           ("roll", 3, math.radians(15)), ("pitch", 4, math.radians(15)),
                                           ("mov_gamma", 5, math.radians(15))])
def test_table_4_1_single_dof_about_offset(name, axis, amp):
    off = np.array([0.0, 0.1, -0.05, math.radians(15), math.radians(-15), math.radians(15)])
    off[axis] = 0.0 if axis in (0, 1, 3, 4, 5) else off[axis]
    law = thesis_law(name, HOME, offset=off)
    t = np.linspace(0, 1 / 0.7, 200)
    pose, _, _ = law.sample(t)
    moving = np.ptp(pose, axis=0)
    assert moving[axis] == pytest.approx(2 * amp, rel=1e-3)
    others = [j for j in range(6) if j != axis]
    np.testing.assert_allclose(moving[others], 0.0, atol=1e-15)
    np.testing.assert_allclose(pose[0], HOME + off, atol=1e-15)


def test_unknown_law_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="mov_x"):
        thesis_law("law7", HOME)
    assert "mov_alpha" in LAW_NAMES


def _fd(fun, t, h=1e-5):
    return (fun(t + h) - fun(t - h)) / (2 * h)


@pytest.mark.parametrize("name", ["law1", "law2", "mov_alpha", "mov_beta", "mov_gamma"])
def test_derivatives_match_finite_differences(name):
    off = np.array([0.05, -0.1, 0.02, math.radians(10), math.radians(-12), math.radians(14)])
    law = thesis_law(name, HOME, offset=off)
    t = np.linspace(0.0, 2.0, 37)
    pose, twist, accel = law.sample(t)
    np.testing.assert_allclose(twist[:, :3], _fd(lambda s: law.sample(s)[0][:, :3], t), atol=1e-8)
    np.testing.assert_allclose(accel, _fd(lambda s: law.sample(s)[1], t), atol=1e-6)
    # omega from the skew matrix dR/dt R^T (App. B eq. B.14/B.15)
    h = 1e-6
    for k in range(0, t.size, 6):
        Rp = _R(law.sample(np.array([t[k] + h]))[0][0, 3:])
        Rm = _R(law.sample(np.array([t[k] - h]))[0][0, 3:])
        Om = (Rp - Rm) / (2 * h) @ _R(pose[k, 3:]).T
        np.testing.assert_allclose([Om[2, 1], Om[0, 2], Om[1, 0]], twist[k, 3:], atol=1e-7)


def test_general_sinusoid_vectorized_shapes_and_rates():
    m = SinusoidalMotion.make(HOME, [0.01, 0.02, 0.03, 0.1, 0.2, 0.3], [0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
                              [0, 1, 2, 3, 4, 5])
    t = np.linspace(0, 1, 24).reshape(4, 6)
    p, tw, ac = m.sample(t)
    assert p.shape == tw.shape == ac.shape == (4, 6, 6)
    q, qd, qdd = m.euler(t)
    tw2, ac2 = euler_to_twist_accel(q, qd, qdd)
    np.testing.assert_array_equal(tw, tw2)
    with pytest.raises(ValueError, match="frequency"):
        SinusoidalMotion.make(HOME, 0.1, -1.0)


def test_matches_core_rotations_when_available():
    rot = pytest.importorskip("hexaglide_kinematics.rotations")
    rng = np.random.default_rng(2)
    rpy, rd, rdd = rng.normal(size=(3, 10, 3)) * 0.4
    q = np.concatenate([np.zeros((10, 3)), rpy], 1)
    tw, ac = euler_to_twist_accel(q, np.concatenate([np.zeros((10, 3)), rd], 1),
                                  np.concatenate([np.zeros((10, 3)), rdd], 1))
    np.testing.assert_allclose(tw[:, 3:], rot.omega_from_rpy_rates(rpy, rd), atol=1e-14)
    np.testing.assert_allclose(ac[:, 3:], rot.omega_dot_from_rpy(rpy, rd, rdd), atol=1e-14)
