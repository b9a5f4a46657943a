"""The mock plant: exact forward dynamics every sub-step; equilibrium; servo tracking; the rigid mechanism."""
import numpy as np

from hexaglide_kinematics import load_robot
from hexaglide_drivers.config import load_drive_config
from hexaglide_drivers.plant import PlantParams, SliderPlant


def _plant(**mock):
    cfg = load_drive_config(overrides={"mock": mock} if mock else None)
    return SliderPlant(PlantParams.from_config(cfg), load_robot()), cfg


def test_mechanism_is_the_full_forward_dynamics():
    plant, _ = _plant()
    robot = plant.robot
    rng = np.random.default_rng(3)
    for _ in range(3):
        plant.lam = rng.uniform(-0.1, 0.1, 6)
        plant.lamd = rng.uniform(-0.3, 0.3, 6)
        plant.pose = robot.fk(plant.lam, plant.pose)
        for _ in range(3):
            tau = rng.uniform(-400, 400, 6)
            ref = robot.forward_dynamics(plant.lam, plant.lamd, tau, guess=plant.pose)
            np.testing.assert_allclose(plant.mechanism_accel(tau), ref, rtol=1e-10, atol=1e-10)


def test_every_sub_step_integrates_the_exact_forward_dynamics():
    """One unpowered sub-step from a moving state: lambda-dot changes by h x the full model's lambda-ddot at the
    state it started from (semi-implicit Euler), and pose / twist follow the new slider state."""
    plant, _ = _plant()
    robot = plant.robot
    plant.lamd = np.array([0.2, -0.1, 0.05, 0.1, -0.2, 0.15])
    lam0, lamd0, pose0 = plant.lam.copy(), plant.lamd.copy(), plant.pose.copy()
    # the rail force of this sub-step: belt (motor at rest, brake closed) minus guide friction
    p = plant.p
    tau = (p.k_belt * (plant.xm - lam0) + p.c_belt * (0.0 - lamd0) - p.c_visc * lamd0
           - p.f_coul * np.tanh(lamd0 / p.v_eps))
    expect = robot.forward_dynamics(lam0, lamd0, tau, guess=pose0)
    h = 1e-3
    plant.step(h, plant.xm[None].copy(), np.zeros((1, 6)), np.zeros(6), np.zeros(6), np.zeros(6, bool))
    np.testing.assert_allclose(plant.lamd, lamd0 + h * expect, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(plant.lam, lam0 + h * plant.lamd, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(robot.ik(plant.pose), plant.lam, atol=1e-12)
    np.testing.assert_allclose(robot.ik_velocity(plant.pose, plant.twist), plant.lamd, atol=1e-12)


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
    np.testing.assert_allclose(plant.t, 750 * T, rtol=1e-12)
    # the balance sees the payload moving with the platform (its weight and inertia)
    w_bal = plant.balance_wrench()
    np.testing.assert_allclose(w_bal, plant.robot.balance_wrench(plant.pose, plant.twist, plant.accel))


def test_rigid_mechanism_is_a_free_mass_per_carriage():
    plant, _ = _plant(mechanism="rigid")
    tau = np.full(6, 80.0)
    np.testing.assert_allclose(plant.mechanism_accel(tau), tau / plant.robot.slider_mass)
    nsub, T = 4, 0.004
    plant.step(T, np.tile(plant.xm, (nsub, 1)), np.zeros((nsub, 6)), np.zeros(6), np.zeros(6), np.zeros(6, bool))
    assert np.all(np.isfinite(plant.lam)) and plant.end_stop_hits == 0


def test_end_stop_clamps_and_counts():
    plant, _ = _plant(mechanism="rigid")
    plant.lam = plant.xm = plant.lam_max - 1e-4         # belt unloaded, carriage 0.1 mm from the end, 1 m/s
    plant.lamd = np.full(6, 1.0)
    plant.step(0.004, np.tile(plant.xm, (4, 1)), np.zeros((4, 6)), np.zeros(6), np.zeros(6), np.zeros(6, bool))
    assert plant.end_stop_hits == 1
    np.testing.assert_array_equal(plant.lam, plant.lam_max)
    np.testing.assert_array_equal(plant.lamd, 0.0)


def test_obsolete_mechanism_refresh_key_warns():
    import pytest
    with pytest.warns(FutureWarning, match="mechanism_refresh is obsolete"):
        plant, _ = _plant(mechanism_refresh=0.02)
    assert plant.full


def test_plant_kernel_runs_as_plain_python_with_the_same_result(tmp_path):
    """NUMBA_DISABLE_JIT=1: the plant's step kernel is the same source as plain Python (agreement to 1e-12)."""
    import os
    import subprocess
    import sys
    code = """
import sys
import numpy as np
from hexaglide_kinematics import load_robot
from hexaglide_drivers.config import load_drive_config
from hexaglide_drivers.plant import PlantParams, SliderPlant
p = SliderPlant(PlantParams.from_config(load_drive_config()), load_robot())
for k in range(5):
    p.step(0.004, np.tile(p.xm, (4, 1)) + 0.002, np.zeros((4, 6)), np.zeros(6), np.zeros(6), np.ones(6, bool))
np.save(sys.argv[1], np.concatenate([p.lam, p.lamd, p.xm, p.vm, p.force, p.tau, p.pose, p.twist, p.accel]))
"""
    from pathlib import Path
    src = Path(__file__).resolve().parents[2]                        # src/: this tree's packages, not an install
    path = os.pathsep.join([str(src / "hexaglide_kinematics"), str(src / "hexaglide_drivers"),
                            os.environ.get("PYTHONPATH", "")])
    outs = []
    for name, extra in (("compiled", {}), ("python", {"NUMBA_DISABLE_JIT": "1"})):
        out = tmp_path / f"{name}.npy"
        subprocess.run([sys.executable, "-c", code, str(out)], env=dict(os.environ, PYTHONPATH=path, **extra),
                       check=True, timeout=600)
        outs.append(np.load(out))
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-12, atol=1e-12)
