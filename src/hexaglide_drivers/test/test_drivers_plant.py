"""The mock plant: its linearised mechanism equals the full forward dynamics; equilibrium; servo tracking."""
import numpy as np

from hexaglide_kinematics import load_robot
from hexaglide_drivers.config import load_drive_config
from hexaglide_drivers.plant import PlantParams, SliderPlant


def _plant(**mock):
    cfg = load_drive_config(overrides={"mock": mock} if mock else None)
    return SliderPlant(PlantParams.from_config(cfg), load_robot()), cfg


def test_linearised_mechanism_matches_full_forward_dynamics():
    plant, _ = _plant()
    robot = plant.robot
    rng = np.random.default_rng(3)
    for _ in range(3):
        plant.lam = rng.uniform(-0.1, 0.1, 6)
        plant.lamd = rng.uniform(-0.3, 0.3, 6)
        plant._relinearise()
        for _ in range(3):
            tau = rng.uniform(-400, 400, 6)
            ref = robot.forward_dynamics(plant.lam, plant.lamd, tau, guess=plant.pose)
            np.testing.assert_allclose(plant._a0 + plant._Minv @ tau, ref, rtol=1e-8, atol=1e-8)


def test_starts_in_static_equilibrium_brakes_and_servo_hold():
    plant, cfg = _plant()
    lam0 = plant.lam.copy()
    # the belts carry the static rail forces of the full model (legs, platform, payload, gravity)
    assert np.all(np.abs(plant.tau) > 10.0)
    nsub, T = 4, 0.004
    off = np.zeros(6)
    for _ in range(100):                     # brakes closed
        plant.step(T, np.tile(plant.xm, (nsub, 1)), np.zeros((nsub, 6)), off, off, np.zeros(6, bool))
    np.testing.assert_allclose(plant.lam, lam0, atol=1e-6)
    x_hold = plant.xm.copy()
    for _ in range(250):                     # servo holds the motor position
        plant.step(T, np.tile(x_hold, (nsub, 1)), np.zeros((nsub, 6)), off, off, np.ones(6, bool))
    np.testing.assert_allclose(plant.xm, x_hold, atol=2e-5)
    np.testing.assert_allclose(plant.lam, lam0, atol=5e-5)


def test_servo_tracks_a_sinusoid_with_velocity_offset_and_respects_force_limit():
    plant, cfg = _plant()
    nsub, T = 4, 0.004
    x0 = plant.xm.copy()
    A, w = 0.02, 2 * np.pi * 0.5
    err = []
    for k in range(750):
        t = (k + np.arange(1, nsub + 1) / nsub) * T
        xr = x0 + (A * np.sin(w * t))[:, None]
        voff = np.full(6, A * w * np.cos(w * (k + 1) * T))
        plant.step(T, xr, np.zeros((nsub, 6)), voff, np.zeros(6), np.ones(6, bool))
        if k > 250:
            err.append(np.max(np.abs(plant.xm - xr[-1])))
        assert np.all(np.abs(plant.force) <= plant.p.force_limit + 1e-9)
    assert max(err) < 1e-3
    assert plant.end_stop_hits == 0


def test_rigid_mechanism_is_a_free_mass_per_carriage():
    plant, _ = _plant(mechanism="rigid")
    tau = np.full(6, 80.0)
    np.testing.assert_allclose(plant._a0 + plant._Minv @ tau, tau / plant._slider_mass)
