"""Controller.cycle closing the loop over the mock drives' servo + coupled-mechanism plant (no CAN, deterministic).

hexaglide_drivers.plant.SliderPlant is the plant behind the mock drives: position loop -> PI velocity loop -> force
limit, motor/pulley inertia, belt compliance, friction, and the six carriages coupled through the full forward
dynamics with the payload. Here a CSP drive is emulated as the mock does it (the new target is reached at the end
of the SYNC period, linear interpolation inside it; velocity and torque offsets added), so the effect of the
feedforward on the TCP tracking error of motion law 1 (thesis Table 2-3: x = 0.5 sin(2 pi 0.7 t)) is measured
without the timing noise of a loaded machine. The multi-process version is tests/test_controller_hil.py.
"""
from types import SimpleNamespace

import numpy as np
import pytest

from hexaglide_drivers.cycle import CycleFeedback

from hexaglide_hil.control.controller import Controller
from hexaglide_hil.control.controller_config import ControllerConfig
from hexaglide_hil.control.supervisor import Setpoint
from hexaglide_kinematics import load_robot

DT = 0.004
W = 2 * np.pi * 0.7


def run_law1(ff: str, seconds: float = 6.5, amp: float = 0.5, belt: bool = True, **cfg):
    from hexaglide_drivers.config import load_drive_config
    from hexaglide_drivers.plant import PlantParams, SliderPlant
    robot = load_robot()
    params = PlantParams.from_config(load_drive_config())
    plant = SliderPlant(params, robot)
    clock = SimpleNamespace(t=1000.0)
    k = float(np.mean(params.k_belt)) if belt else 0.0      # belt compliance compensation with the axis' stiffness
    ctl = Controller(robot, ControllerConfig(feedforward=ff, belt_stiffness=k, **cfg), DT, clock=lambda: clock.t)
    t0 = clock.t

    def law(t):
        p = np.tile(robot.home_pose, (len(t), 1))
        tw, ac = np.zeros_like(p), np.zeros_like(p)
        p[:, 0] = amp * np.sin(W * t)
        tw[:, 0] = amp * W * np.cos(W * t)
        ac[:, 0] = -amp * W * W * np.sin(W * t)
        return p, tw, ac

    def fb():
        return CycleFeedback.simulated(plant.lam, plant.lamd, plant.force)

    nsub = 8
    s = (np.arange(1, nsub + 1) / nsub)[:, None]
    prev = plant.lam.copy()
    ctl.cycle(fb())
    assert ctl.arm()[0]
    errs, forces = [], []
    for k in range(int(seconds / DT)):
        if k % 5 == 0:     # 50 Hz messages, 6 points 10 ms apart
            tt = clock.t + np.arange(6) * 0.01
            p, tw, ac = law(tt - t0)
            ctl.submit(Setpoint(clock.t, "hexaglide_base", tt, p, tw, ac, clock.t))
        cmd = ctl.cycle(fb())
        plant.step(DT, prev + (cmd.position - prev) * s, np.zeros((nsub, 6)), cmd.velocity, cmd.force,
                   np.ones(6, bool))
        prev = cmd.position.copy()
        clock.t += DT
        forces.append(np.abs(cmd.force).max())
        if ctl.state == "tracking" and clock.t - t0 > 3.5:
            meas = robot.fk(plant.lam, guess=robot.home_pose)
            ref, _, _ = law(np.array([clock.t - t0]))
            errs.append(meas[:3] - ref[0, :3])
    assert ctl.state == "tracking" and ctl.violations == 0
    e = np.array(errs)
    return np.sqrt(np.mean(e ** 2, axis=0)), np.abs(e).max(axis=0), max(forces)


@pytest.fixture(scope="module")
def results():
    return {ff: run_law1(ff) for ff in ("full", "none")}


def test_law1_tracking_with_full_feedforward_within_bound(results):
    rms, mx, fmax = results["full"]
    print(f"motion law 1, full feedforward: TCP RMS x {rms[0] * 1e3:.3f} mm, max {mx[0] * 1e3:.3f} mm; "
          f"peak feedforward {fmax:.0f} N")
    assert rms[0] < 0.3e-3 and mx[0] < 0.6e-3        # stated bound: 0.3 mm RMS, 0.6 mm max at 0.5 m / 0.7 Hz
    assert np.all(rms[1:] < 0.2e-3)                   # no cross-coupling into y, z (belt stretch compensated)
    assert fmax > 50.0                                # the feedforward is really applied


def test_full_feedforward_cuts_the_tracking_error_substantially(results):
    full, none = results["full"][0][0], results["none"][0][0]
    print(f"motion law 1 TCP RMS x: full {full * 1e3:.3f} mm, none {none * 1e3:.3f} mm ({none / full:.0f}x)")
    assert full < none / 5.0                          # issue target: >= 5x better with the full feedforward
