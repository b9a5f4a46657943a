"""The setpoint's sample time on the cycle grid (Controller._sample_time): a real-time core wakes with jitter, and a
target sampled at the wake-up's wall clock moves by v (dt + jitter) while the generator steps dt. The catch-up was
a one-cycle acceleration impulse (measured in the closed loop: -5.5 rad/s^2 in pitch, a 25 Hz ringing of the plant);
on the grid the commanded motion stays the setpoint's, and a late cycle is caught up smoothly."""
import os
import sys

import numpy as np
import pytest

from hexaglide_hil.control.controller import Controller
from hexaglide_hil.control.controller_config import ControllerConfig
from hexaglide_kinematics import load_robot

sys.path.insert(0, os.path.dirname(__file__))
from test_ctrl_helpers import DT, Clock, feedback, law_setpoint  # noqa: E402


AMP = 0.02      # [m] motion law 1 scaled to a sea state's slider speeds (0.09 m/s; law 1 itself: 2.2 m/s)


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _run(robot, jitter: float, late_cycle: int | None = None, wall_clock: bool = False):
    """Motion law 1 at ``AMP`` (setpoints every 5 cycles) through the controller with ideal drives; the clock of
    each cycle is the grid + uniform jitter in [0, jitter] (+ one cycle 3 ms late). Returns the generator's commanded
    slider accelerations once tracking. ``wall_clock``: sampled at the cycle's clock, as before the grid."""
    clock = Clock()
    t0 = clock.t
    c = Controller(robot, ControllerConfig(soft_start_scale=0.3, soft_start_velocity_scale=0.3), DT, clock=clock)
    if wall_clock:
        c._sample_time = lambda now: now
    rng = np.random.default_rng(3)
    lam = np.zeros(6)
    acc = []
    for k in range(2500):
        grid = t0 + k * DT
        clock.t = grid + rng.uniform(0.0, jitter) + (0.003 if k == late_cycle else 0.0)
        if k % 5 == 0:
            c.submit(law_setpoint(robot, grid, t0, amp=AMP))
        if k == 2:
            c.arm()
        cmd = c.cycle(feedback(lam))
        lam = cmd.position
        if c.state == "tracking" and k > 1200:
            acc.append(c.record.lamdd_cmd.copy())
    return np.array(acc)


def test_wake_up_jitter_no_longer_reaches_the_command(robot):
    smooth = np.abs(_run(robot, 0.0)).max()
    on_grid = np.abs(_run(robot, 0.0015)).max()
    at_wall_clock = np.abs(_run(robot, 0.0015, wall_clock=True)).max()     # the former behaviour
    print(f"max commanded slider acceleration: no jitter {smooth:.2f}, 1.5 ms jitter on the grid {on_grid:.2f}, "
          f"at the wall clock {at_wall_clock:.2f} m/s^2")
    assert on_grid < 2.0 * smooth
    assert at_wall_clock > 4.0 * on_grid


def test_a_late_cycle_is_caught_up_smoothly(robot):
    smooth = np.abs(_run(robot, 0.0)).max()
    late = np.abs(_run(robot, 0.0, late_cycle=1800)).max()
    late_wall = np.abs(_run(robot, 0.0, late_cycle=1800, wall_clock=True)).max()
    print(f"one cycle 3 ms late: max commanded slider acceleration {late:.2f} (at the wall clock {late_wall:.2f}, "
          f"none {smooth:.2f}) m/s^2")
    assert late < 2.0 * smooth and late_wall > 4.0 * late
