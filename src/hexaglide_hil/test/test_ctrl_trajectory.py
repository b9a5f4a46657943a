"""Unit tests of the ruckig wrapper (hexaglide_hil.control.slider_trajectory)."""
import numpy as np
import pytest

from hexaglide_hil.control.slider_trajectory import SliderLimits, SliderTrajectory, clamp_target
from hexaglide_kinematics.configio import ConfigError, Section

DT = 0.004
LIM = SliderLimits(np.full(6, 2.5), np.full(6, 15.0), np.full(6, 200.0))
W = 2 * np.pi * 0.7


def ref(t):
    return (np.full(6, 0.5 * np.sin(W * t)), np.full(6, 0.5 * W * np.cos(W * t)),
            np.full(6, -0.5 * W * W * np.sin(W * t)))


def within_limits(states, lim, dt):
    v = np.array([s.velocity for s in states])
    a = np.array([s.acceleration for s in states])
    p = np.array([s.position for s in states])
    tol = 1 + 1e-6
    assert np.all(np.abs(v) <= lim.v_max * tol)
    assert np.all(np.abs(a) <= lim.a_max * tol)
    assert np.all(np.abs(np.diff(a, axis=0)) <= lim.j_max * dt * tol + 1e-9)
    assert np.all(np.abs(np.diff(p, axis=0)) <= lim.v_max * dt * tol + 1e-12)


def test_clamp_target_keeps_the_velocity_limit_reachable():
    v, a, changed = clamp_target(np.array([3.0, 2.4, -2.4, 0, 0, 0]), np.array([0, 10.0, -10.0, 20.0, 0, 0]), LIM)
    assert changed
    assert np.all(np.abs(v) <= LIM.v_max)
    assert np.all(np.abs(a) <= np.sqrt(2 * LIM.j_max * (LIM.v_max - np.abs(v))) + 1e-12)
    assert abs(a[3]) <= LIM.a_max[3]
    v2, a2, changed2 = clamp_target(np.full(6, 0.1), np.full(6, 0.1), LIM)
    assert not changed2 and np.array_equal(v2, np.full(6, 0.1))


def test_feasible_reference_is_reproduced_exactly():
    tr = SliderTrajectory(LIM, DT)
    tr.reset(*ref(0.0))
    for k in range(1, 800):
        r = tr.step(*ref(k * DT))
        assert not r.fallback
        np.testing.assert_allclose(r.state.position, ref(k * DT)[0], atol=1e-9)


def test_step_target_is_followed_within_limits_and_reached():
    tr = SliderTrajectory(LIM, DT)
    tr.reset(np.zeros(6))
    states = [tr.state]
    goal = np.array([0.3, -0.2, 0.1, 0.0, 0.05, -0.3])
    for _ in range(1000):
        r = tr.step(goal, np.zeros(6), np.zeros(6))
        states.append(r.state)
        if r.finished:
            break
    assert r.finished
    np.testing.assert_allclose(states[-1].position, goal, atol=1e-9)
    within_limits(states, LIM, DT)


def test_stop_is_jerk_limited_and_ends_at_rest():
    tr = SliderTrajectory(LIM, DT)
    tr.reset(np.zeros(6), np.full(6, 2.0), np.full(6, 5.0))
    states = [tr.state]
    for _ in range(500):
        r = tr.stop_step()
        states.append(r.state)
        if r.finished:
            break
    assert r.finished and np.all(np.abs(states[-1].velocity) < 1e-9)
    within_limits(states, LIM, DT)


@pytest.mark.parametrize("target", [np.full(6, 1e9), np.full(6, np.nan)])
def test_ruckig_errors_fall_back_to_a_safe_stop(target):
    tr = SliderTrajectory(LIM, DT)
    tr.reset(np.zeros(6), np.full(6, 1.0), np.zeros(6))
    states = [tr.state]
    for _ in range(400):
        r = tr.step(target, np.zeros(6), np.zeros(6))
        assert r.fallback and r.error
        states.append(r.state)
    assert np.all(states[-1].velocity == 0.0)
    assert tr.failures == 400
    within_limits(states, LIM, DT)


def test_limits_from_config_name_the_key():
    lim = SliderLimits.from_section(Section({"velocity": 2.0, "acceleration": [1, 2, 3, 4, 5, 6], "jerk": 100},
                                            "controller.yaml", "limits"))
    assert lim.a_max[5] == 6.0 and lim.v_max[0] == 2.0
    with pytest.raises(ConfigError, match="limits.acceleration"):
        SliderLimits.from_section(Section({"velocity": 2.0, "acceleration": [1, 2], "jerk": 100},
                                          "controller.yaml", "limits"))
    with pytest.raises(ConfigError, match="limits.jerk"):
        SliderLimits.from_section(Section({"velocity": 2.0, "acceleration": 1.0, "jerk": -1},
                                          "controller.yaml", "limits"))
