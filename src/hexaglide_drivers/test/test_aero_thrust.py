"""Rotor thrust model (model scale): thrust, moment at the TCP, relative-wind damping, parameters."""
import math

import numpy as np
import pytest

from hexaglide_drivers.aero_model import RotorThrustModel, rotor_geometry_from_robot_config

RHO, R, CT, U = 1.2, 1.0, 0.75, 1.316


def _model(**kw):
    params = dict(air_density=RHO, rotor_radius=R, thrust_coefficient=CT, wind_speed=U)
    params.update(kw)
    return RotorThrustModel.from_params(params)


def test_hub_geometry_comes_from_the_robot_payload():
    geo = rotor_geometry_from_robot_config()
    assert geo is not None
    assert np.allclose(geo["hub_position"], [-0.1, 0.0, 1.7]) and np.allclose(geo["rotor_axis"], [1, 0, 0])
    m = _model()
    assert np.allclose(m.hub_position, geo["hub_position"])


def test_thrust_and_moment_at_rest():
    m = _model()
    w = m.wrench(np.array([0, 0, 0.98, 0, 0, 0.0]), np.zeros(6))
    t = 0.5 * RHO * math.pi * R ** 2 * CT * U ** 2
    assert w[0] == pytest.approx(t) and abs(w[1]) < 1e-12 and abs(w[2]) < 1e-12
    # M = r_hub x F with r_hub = (-0.1, 0, 1.7): (0, 1.7 T, 0)
    assert np.allclose(w[3:], [0.0, 1.7 * t, 0.0])


def test_platform_motion_changes_thrust_as_relative_wind():
    m = _model()
    pose = np.zeros(6)
    t0 = m.thrust(pose, np.zeros(6))
    tw = m.thrust(pose, np.array([0.2, 0, 0, 0, 0, 0]))          # moving downwind: less relative wind
    assert tw == pytest.approx(0.5 * RHO * math.pi * CT * (U - 0.2) ** 2)
    assert tw < t0
    # pitch rate q moves the hub downwind by 1.7 q
    tq = m.thrust(pose, np.array([0, 0, 0, 0, 0.1, 0]))
    assert tq == pytest.approx(0.5 * RHO * math.pi * CT * (U - 0.17) ** 2)
    # linearized damping dT/dv = -rho A C_T U
    eps = 1e-6
    d = (m.thrust(pose, np.array([eps, 0, 0, 0, 0, 0])) - m.thrust(pose, np.array([-eps, 0, 0, 0, 0, 0]))) / (2 * eps)
    assert d == pytest.approx(m.damping_coefficient(), rel=1e-6)
    # tilted rotor (pitch beta): axis (cos b, 0, -sin b), inflow U cos b along it
    b = math.radians(8.0)
    w = m.wrench(np.array([0, 0, 0, 0, b, 0]), np.zeros(6))
    tb = 0.5 * RHO * math.pi * CT * (U * math.cos(b)) ** 2
    assert np.allclose(w[:3], tb * np.array([math.cos(b), 0, -math.sin(b)]))


def test_oscillating_platform_is_damped_by_thrust():
    """Mean power of the aero force on a platform oscillating in surge and pitch is negative (damping)."""
    m = _model()
    t = np.linspace(0, 10, 4001)
    for dof, amp in ((0, 0.05), (4, math.radians(3.0))):
        w = 2 * math.pi * 0.5
        power = []
        for ti in t:
            pose = np.zeros(6)
            tw = np.zeros(6)
            pose[dof] = amp * math.sin(w * ti)
            tw[dof] = amp * w * math.cos(w * ti)
            f = m.wrench(pose, tw, ti)
            power.append(f @ tw)
        assert np.mean(power) < 0.0


def test_gust_and_ramp():
    m = _model(gust_amplitude=0.1, gust_frequency=0.5, ramp_time=2.0)
    assert m.wind(0.0) == 0.0
    assert m.wind(1.0) == pytest.approx(U * (1 + 0.1 * math.sin(math.pi)) * 0.5)
    assert m.wind(2.5) == pytest.approx(U * (1 + 0.1 * math.sin(2 * math.pi * 0.5 * 2.5)))


def test_bad_parameters_are_rejected():
    with pytest.raises(ValueError, match="unknown parameter"):
        RotorThrustModel.from_params({"wind": 3.0})
    with pytest.raises(ValueError, match="thrust_coefficient"):
        RotorThrustModel.from_params({"thrust_coefficient": -1.0})
    with pytest.raises(ValueError, match="rotor_axis"):
        RotorThrustModel.from_params({"rotor_axis": [0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match="pose"):
        _model().wrench(np.zeros(5), np.zeros(6))
