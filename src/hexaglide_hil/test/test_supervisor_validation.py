"""Unit tests of the safety supervisor (hexaglide_hil.control.supervisor): every rejection reason, braking distance."""
import os
import sys
from dataclasses import replace

import numpy as np
import pytest

from hexaglide_hil.control.slider_trajectory import SliderLimits, SliderTrajectory
from hexaglide_hil.control.supervisor import Supervisor, SupervisorConfig, stopping_distance
from hexaglide_kinematics import load_robot

sys.path.insert(0, os.path.dirname(__file__))
from test_ctrl_helpers import law_setpoint  # noqa: E402

NOW = 1000.0


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture()
def sup(robot):
    lim = SliderLimits(robot.v_max, robot.a_max, robot.j_max)
    return Supervisor(robot, lim, SupervisorConfig(), 0.004)


def test_valid_setpoint_is_accepted_with_its_ik(sup, robot):
    v = sup.validate_setpoint(law_setpoint(robot, NOW, NOW - 0.3), None, NOW)
    assert v.ok, v.reason
    sp = v.setpoint
    np.testing.assert_allclose(sp.lam, robot.ik(sp.poses))
    np.testing.assert_allclose(sp.lamd, robot.ik_velocity(sp.poses, sp.twists))


def _bad(sp, **kw):
    return replace(sp, **kw)


@pytest.mark.parametrize("case,match", [
    ("frame", "wrong frame_id"),
    ("nan_pose", "non-finite pose"),
    ("inf_twist", "non-finite twist"),
    ("nan_stamp", "non-finite time"),
    ("huge", "outside the workspace"),
    ("unreachable", "outside the workspace"),
    ("tilt", "outside the workspace"),
    ("fast", "the limits cannot follow"),
    ("future", "in the future"),
    ("stale", "stale on arrival"),
    ("order", "not strictly increasing"),
])
def test_invalid_setpoints_are_rejected_with_a_reason(sup, robot, case, match):
    sp = law_setpoint(robot, NOW, NOW - 0.3)
    p = sp.poses.copy()
    tw = sp.twists.copy()
    if case == "frame":
        sp = _bad(sp, frame_id="world")
    elif case == "nan_pose":
        p[2, 1] = np.nan
        sp = _bad(sp, poses=p)
    elif case == "inf_twist":
        tw[0, 4] = np.inf
        sp = _bad(sp, twists=tw)
    elif case == "nan_stamp":
        sp = _bad(sp, t=np.array([NOW, np.nan, NOW + 0.02, NOW + 0.03, NOW + 0.04]))
    elif case == "huge":
        p[:, 0] = 1e6
        sp = _bad(sp, poses=p)
    elif case == "unreachable":
        p[:, 2] = 3.0
        sp = _bad(sp, poses=p)
    elif case == "tilt":
        p[:, 3] = 1.2
        sp = _bad(sp, poses=p)
    elif case == "fast":
        tw[:, 0] = 50.0
        sp = _bad(sp, twists=tw)
    elif case == "future":
        sp = _bad(sp, t=sp.t + 5.0)
    elif case == "stale":
        sp = _bad(sp, t=sp.t - 1.0)
    elif case == "order":
        sp = _bad(sp, t=sp.t[::-1].copy())
    v = sup.validate_setpoint(sp, None, NOW)
    assert not v.ok
    assert match in v.reason, v.reason
    assert sup.counters["rejected"] == 1


def test_time_going_backwards_and_steps_are_rejected(sup, robot):
    first = sup.validate_setpoint(law_setpoint(robot, NOW, NOW - 0.3), None, NOW).setpoint
    back = law_setpoint(robot, NOW - 0.05, NOW - 0.3)
    v = sup.validate_setpoint(back, first, NOW)
    assert not v.ok and "time going backwards" in v.reason
    jump = law_setpoint(robot, NOW + 0.004, NOW - 0.3)
    p = jump.poses.copy()
    p[:, 1] += 0.05                      # 5 cm sideways from one message to the next
    v = sup.validate_setpoint(replace(jump, poses=p), first, NOW + 0.004)
    assert not v.ok and "step of" in v.reason, v.reason
    ok = sup.validate_setpoint(jump, first, NOW + 0.004)
    assert ok.ok, ok.reason


def test_stopping_distance_bounds_the_real_stop(robot):
    lim = SliderLimits(robot.v_max, robot.a_max, robot.j_max)
    rng = np.random.default_rng(3)
    for _ in range(20):
        v0 = rng.uniform(-1, 1, 6) * lim.v_max * 0.95
        a0 = rng.uniform(-1, 1, 6) * np.minimum(lim.a_max, np.sqrt(2 * lim.j_max * (lim.v_max - np.abs(v0)))) * 0.9
        tr = SliderTrajectory(lim, 0.004)
        tr.reset(np.zeros(6), v0, a0)
        for _ in range(2000):
            r = tr.stop_step()
            if r.finished:
                break
        d = np.where(v0 != 0, np.sign(v0), np.sign(a0))
        fwd, back = stopping_distance(v0, a0, lim.a_max, lim.j_max)
        p = tr.state.position * d
        assert np.all(p <= fwd + 1e-6), (p, fwd)
        assert np.all(-p <= back + 1e-6), (p, back)


def test_must_brake_near_the_stroke_end(sup, robot):
    lam = robot.lam_max - 0.05
    brake, why = sup.must_brake(lam, np.full(6, 2.0), np.zeros(6))
    assert brake and "braking" in why
    brake, _ = sup.must_brake(np.zeros(6), np.full(6, 0.5), np.zeros(6))
    assert not brake


def test_command_backstop(sup, robot):
    z = np.zeros(6)
    assert sup.command_within_limits(z, z, z, z)[0]
    assert not sup.command_within_limits(robot.lam_max + 0.01, z, z, z)[0]
    assert not sup.command_within_limits(z, robot.v_max * 1.01, z, z)[0]
    assert not sup.command_within_limits(z, z, robot.a_max * 1.01, None)[0]
    assert not sup.command_within_limits(z, z, robot.j_max * 0.004 * 1.1, z)[0]
    assert not sup.command_within_limits(np.full(6, np.nan), z, z, z)[0]
