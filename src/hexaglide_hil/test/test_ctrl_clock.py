"""The controller's time base (hexaglide_kinematics.clock_offset, control.core.SyncClock) and why it matters: a target
sampled at a jittered time leaves ruckig's exact path (docs/identification.md, "The mock's chatter")."""
from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest

from hexaglide_kinematics.clock_offset import ClockOffset
from hexaglide_hil.control.core import SyncClock


def test_clock_offset_converts_a_monotonic_reading_to_the_other_clock():
    off = ClockOffset(lambda: time.monotonic() + 1234.5)
    assert off.offset == pytest.approx(1234.5, abs=1e-4)
    mono = time.monotonic()
    assert off.to_other(mono) == pytest.approx(mono + 1234.5, abs=1e-4)
    wall = ClockOffset()
    assert wall.to_other(time.monotonic()) == pytest.approx(time.time(), abs=2e-3)


def test_clock_offset_keeps_the_last_good_offset_when_the_pair_is_split():
    state = {"slow": False, "other": 100.0}

    def read():
        if state["slow"]:
            time.sleep(0.002)                    # the scheduler between the two monotonic readings
        return time.monotonic() + state["other"]
    off = ClockOffset(read)
    good = off.offset
    state["slow"], state["other"] = True, 200.0
    assert not off.update()
    assert off.offset == good
    state["slow"] = False
    assert off.update()
    assert off.offset == pytest.approx(200.0, abs=1e-4)


def test_sync_clock_is_the_deadline_on_the_wall_clock():
    clock = SyncClock()
    assert clock() == pytest.approx(time.time(), abs=2e-3)      # before the first cycle
    deadline = time.monotonic() + 0.0037
    clock.set(deadline)
    assert clock() == pytest.approx(deadline + time.time() - time.monotonic(), abs=2e-4)
    assert clock() == clock()                                   # constant within the cycle


def _run(jitter: float, seconds: float = 5.0):
    """Controller in-process on the identification excitation: the generator's velocity minus the setpoint's IK
    velocity at (SYNC time + command_lead), per tracking cycle; the controller's clock = SYNC time + |N(0, jitter)|
    (the wake-up / decode time it used to read)."""
    from hexaglide_hil.control.controller import Controller
    from hexaglide_hil.control.controller_config import load_controller_config
    from hexaglide_hil.control.supervisor import Setpoint
    from hexaglide_hil.sea.setpoint_sources import build_source
    from hexaglide_drivers.cycle import CycleFeedback
    from hexaglide_kinematics import load_robot
    robot = load_robot()
    dt = 0.004
    rng = np.random.default_rng(3)
    clk = SimpleNamespace(t=1000.0, j=0.0)
    ctl = Controller(robot, load_controller_config(), dt, clock=lambda: clk.t + clk.j)
    src = build_source({"source": "identification", "duration": seconds + 2.0, "ramp_time": 1.0,
                        "identification": {"design": "identification/excitation.yaml"}}, robot)
    lam = robot.ik(robot.home_pose)
    ctl.cycle(CycleFeedback.simulated(lam))
    assert ctl.arm()[0]
    t0, dv = clk.t, []
    for k in range(int(seconds / dt)):
        if k % 5 == 0:
            tt = clk.t + np.arange(21) * 0.01
            p, tw, ac = src.sample(tt - t0)
            ctl.submit(Setpoint(clk.t, "hexaglide_base", tt, p, tw, ac, clk.t))
        clk.j = abs(rng.normal(0.0, jitter)) if jitter else 0.0
        ctl.cycle(CycleFeedback.simulated(lam))
        if ctl.state == "tracking" and clk.t - t0 > 2.0:
            p, tw, _ = src.sample(np.array([clk.t - t0 + ctl.cfg.command_lead]))
            dv.append(ctl.gen.state.velocity - robot.ik_velocity(p[0], tw[0]))
        clk.t += dt
    return np.asarray(dv)


def test_a_target_sampled_at_the_sync_time_is_reproduced_exactly_and_wake_up_jitter_is_filtered():
    exact = _run(0.0)
    assert exact.shape[0] > 500
    assert np.abs(exact).max() < 1e-6                          # ruckig on the exact (fast) path every cycle
    jittered = _run(1e-4)                                      # 0.1 ms of wake-up jitter on the controller's clock
    # the controller samples on its cycle grid (Controller._sample_time), so the jitter leaves no cycle-to-cycle
    # noise: what remains is the grid's constant phase (the first cycle's jitter) times the motion's acceleration
    # (sampled at the jittered clock itself, this run had mm/s of velocity noise: m/s^2 of feedforward noise)
    assert np.abs(np.diff(jittered, axis=0)).max() < 1e-4
    assert np.sqrt(np.mean(jittered ** 2)) < 1e-3
