"""Library-level tests of Controller.cycle with a simulated drive (feedback = last command, one SYNC late)."""
import os
import sys
from dataclasses import replace

import numpy as np
import pytest

from hexaglide_hil.control.controller import Controller
from hexaglide_hil.control.controller_config import ControllerConfig, load_controller_config
from hexaglide_hil.control.supervisor import Setpoint, SupervisorConfig
from hexaglide_kinematics import load_robot
from hexaglide_kinematics.configio import ConfigError

sys.path.insert(0, os.path.dirname(__file__))
from test_ctrl_helpers import DT, Clock, feedback, law1, law_setpoint  # noqa: E402


@pytest.fixture(scope="module")
def robot():
    return load_robot()


# Motion law 1 at 0.5 m / 0.7 Hz starts at full speed (2.2 m/s, no ramp): the default soft start (gentle, for sea
# states that ramp in) would take seconds to catch it, so these tests soft-start with 0.3 of the a/j limits.
FAST_SOFT_START = {"soft_start_scale": 0.3, "soft_start_velocity_scale": 0.3}


class Rig:
    """Controller + ideal drives: the measured position is the command of the previous cycle."""

    def __init__(self, robot, cfg=None):
        self.robot = robot
        self.clock = Clock()
        self.t0 = self.clock.t
        self.ctl = Controller(robot, cfg or ControllerConfig(**FAST_SOFT_START), DT, clock=self.clock)
        self.lam = np.zeros(6)
        self.cmds = []
        self.homed = True
        self.enabled = True
        self.faults = []

    def step(self, n=1, stream=True, every=5):
        for _ in range(n):
            k = int(round((self.clock.t - self.t0) / DT))
            if stream and k % every == 0:
                self.ctl.submit(law_setpoint(self.robot, self.clock.t, self.t0))
            cmd = self.ctl.cycle(feedback(self.lam, self.homed, self.enabled, self.faults))
            self.cmds.append(cmd)
            if self.enabled:
                self.lam = cmd.position
            self.clock.t += DT
        return self.cmds[-1]

    def run_until(self, state, limit=2000, **kw):
        for _ in range(limit):
            self.step(**kw)
            if self.ctl.state == state:
                return True
        return False

    def arm_and_track(self):
        """Stream two cycles, arm and run until the controller tracks the setpoint."""
        self.step(2)
        self.ctl.arm()
        assert self.run_until("tracking", 1500)


def test_config_file_loads_and_bad_values_name_the_key():
    cfg = load_controller_config()
    assert cfg.feedforward in ("none", "merlet", "full")
    with pytest.raises(ConfigError, match="feedforward"):
        load_controller_config(overrides={"feedforward": "magic"})
    with pytest.raises(ConfigError, match="supervisor.stall_timeout"):
        load_controller_config(overrides={"supervisor": {"stall_timeout": -1.0}})


def test_no_motion_unless_armed_and_homed(robot):
    rig = Rig(robot)
    rig.homed = False
    rig.step(20)
    ok, why = rig.ctl.arm()
    assert not ok and "homed" in why
    assert rig.ctl.state == "disarmed"
    np.testing.assert_array_equal(rig.lam, np.zeros(6))     # streamed setpoints moved nothing
    rig.homed = True
    rig.step(1)
    assert rig.ctl.arm()[0]
    assert rig.run_until("tracking", 1000)


def test_soft_start_then_exact_tracking_of_motion_law_1(robot):
    rig = Rig(robot)
    rig.step(2)
    rig.ctl.arm()
    assert rig.run_until("soft_start", 10)
    assert rig.run_until("tracking", 1500)
    rig.step(150)          # the generator converges jerk-limited onto the setpoint after the soft start
    errs = []
    for _ in range(500):
        rig.step()
        t_cmd = rig.clock.t - DT - rig.t0 + rig.ctl.cfg.command_lead
        p, _, _ = law1(robot, t_cmd)
        errs.append(rig.cmds[-1].position - robot.ik(p[0]))
    assert rig.ctl.state == "tracking"
    # the commanded sliders are the setpoint's IK (quintic interpolation of 10 ms points): sub-micrometre
    assert np.max(np.abs(errs)) < 2e-6
    assert np.max(np.abs(rig.cmds[-1].force)) > 10.0     # full-model feedforward is there


def test_stall_stops_jerk_limited_holds_and_resumes(robot):
    rig = Rig(robot)
    rig.arm_and_track()
    rig.step(100)
    assert rig.run_until("holding", 200, stream=False)
    held = rig.lam.copy()
    rig.step(50, stream=False)
    np.testing.assert_array_equal(rig.lam, held)
    assert "stall" in rig.ctl.reason
    assert rig.run_until("soft_start", 20)
    assert rig.run_until("tracking", 1500)


def test_estop_and_drive_fault_end_the_motion(robot):
    rig = Rig(robot)
    rig.arm_and_track()
    rig.ctl.estop()
    rig.enabled = False                                 # the master's quick stop
    rig.step(3)
    assert rig.ctl.state == "estop"
    assert not rig.ctl.arm()[0]
    rig.ctl.recover()
    rig.enabled = True
    rig.step(1)
    assert rig.ctl.state == "disarmed"
    rig.ctl.arm()
    assert rig.run_until("tracking", 1500)
    rig.faults = ["slider_3: EMCY 0x2310 overcurrent"]
    rig.step(1)
    assert rig.ctl.state == "fault" and "slider_3" in rig.ctl.reason


def test_disarm_stops_then_disarms_and_park_reaches_the_park_pose(robot):
    rig = Rig(robot)
    rig.arm_and_track()
    rig.ctl.disarm()
    assert rig.run_until("disarmed", 500)
    held = rig.lam.copy()
    rig.step(20)
    v = np.array([c.velocity for c in rig.cmds[-20:]])
    assert np.all(v == 0.0)
    np.testing.assert_array_equal(rig.lam, held)           # disarmed: streamed setpoints move nothing
    rig.ctl.arm()
    assert rig.run_until("tracking", 1500)
    rig.ctl.park()
    assert rig.run_until("parked", 3000)
    np.testing.assert_allclose(rig.lam, rig.ctl.park_lam, atol=1e-9)


def _fuzzed(rng, robot, now, t0, last_t):
    kind = rng.integers(0, 10)
    sp = law_setpoint(robot, now, t0, n=int(rng.integers(1, 6)))
    p, tw, ac, t = sp.poses.copy(), sp.twists.copy(), sp.accels.copy(), sp.t.copy()
    if kind == 0:
        p[rng.integers(len(t)), rng.integers(6)] = np.nan
    elif kind == 1:
        p = p + rng.normal(0, 1e3, p.shape)                               # huge
    elif kind == 2:
        p[:, :3] += rng.uniform(-2, 2, 3)                                 # out of reach / jumps
    elif kind == 3:
        p[:, 3:] += rng.uniform(-0.5, 0.5, 3)                             # big tilt jump
    elif kind == 4:
        tw = tw + rng.normal(0, 20, tw.shape)
        ac = ac + rng.normal(0, 500, ac.shape)
    elif kind == 5:
        t = t - rng.uniform(0, 0.5)                                       # time going backwards / stale
    elif kind == 6:
        p[:, :3] += rng.uniform(-0.004, 0.004, 3)                         # small steps (accepted, smoothed)
    elif kind == 7:
        return replace(sp, frame_id="map")
    elif kind == 8:
        p = rng.uniform(-1.5, 1.5, p.shape)                               # random poses
        p[:, 2] += 0.98
    return replace(sp, poses=p, twists=tw, accels=ac, t=t, stamp=float(t[0]))


def test_fuzzed_setpoints_never_produce_a_command_outside_the_limits(robot):
    """>= 10,000 fuzzed setpoints (NaN, huge, out of reach, jumps, wrong frame, stale, random), one per cycle."""
    rng = np.random.default_rng(42)
    # feedforward off: the forces do not affect the motion limits and the fuzz stays within the time budget
    # (and FK/dynamics off the setpoint every 4th cycle: they do not move the sliders)
    rig = Rig(robot, ControllerConfig(feedforward="none", transition_dynamics_every=4, **FAST_SOFT_START,
                                      supervisor=SupervisorConfig(min_message_interval=0.0)))
    rig.step(2, stream=False)
    rig.ctl.arm()
    lim = rig.ctl.limits
    sup = rig.ctl.supervisor
    prev = None
    n_sp, accepted = 0, 0
    states = set()
    while n_sp < 10_000:
        now = rig.clock.t
        for _ in range(2):                       # two fuzzed messages per cycle (5,000 cycles)
            sp = _fuzzed(rng, robot, now, rig.t0, None)
            accepted += rig.ctl.submit(sp).ok
            n_sp += 1
        cmd = rig.step(1, stream=False)
        states.add(rig.ctl.state)
        tol = 1 + 1e-6
        assert np.all(np.isfinite(cmd.position)) and np.all(np.isfinite(cmd.velocity)) and np.all(np.isfinite(cmd.force))
        assert np.all(cmd.position >= robot.lam_min) and np.all(cmd.position <= robot.lam_max)
        assert np.all(np.abs(cmd.velocity) <= lim.v_max * tol)
        s = rig.ctl.gen.state
        assert np.all(np.abs(s.acceleration) <= lim.a_max * tol)
        if prev is not None:
            assert np.all(np.abs(cmd.position - prev[0]) <= lim.v_max * DT * tol + 1e-12)
            assert np.all(np.abs(s.acceleration - prev[1]) <= lim.j_max * DT * tol + 1e-9)
        prev = (cmd.position.copy(), s.acceleration.copy())
        if rig.ctl.state in ("disarmed", "parked"):
            rig.ctl.arm()
    assert rig.ctl.violations == 0
    assert sup.counters.get("rejected", 0) > 5000 and accepted > 500
    assert {"tracking", "stopping"} <= states


def test_pose_stamped_setpoints_are_differentiated_and_yield_to_trajectories(robot):
    """PoseStamped stream (velocity/acceleration estimated by backward differences) is tracked; while a
    trajectory stream is fresh, pose messages are ignored."""
    from hexaglide_hil.control.setpoints import PoseDifferentiator
    rig = Rig(robot)
    diff = PoseDifferentiator()
    rig.step(2, stream=False)
    rig.ctl.arm()

    def pose_msg():
        now = rig.clock.t
        p, _, _ = law1(robot, now - rig.t0, amp=0.1)
        tw, ac = diff(now, p[0])
        return Setpoint(now, "hexaglide_base", np.array([now]), p, tw[None], ac[None], now, "pose")

    for k in range(1500):
        if k % 2 == 0:                     # 125 Hz pose stream
            assert rig.ctl.submit(pose_msg()).ok
        rig.step(1, stream=False)
    assert rig.ctl.state == "tracking"
    p, tw, _ = law1(robot, rig.clock.t - DT - rig.t0 + rig.ctl.cfg.command_lead, amp=0.1)
    assert np.max(np.abs(rig.lam - robot.ik(p[0]))) < 2e-3       # finite-difference velocity: mm-level
    rig.ctl.submit(law_setpoint(robot, rig.clock.t, rig.t0, amp=0.1))
    v = rig.ctl.submit(pose_msg())
    assert v.ok and "ignored" in v.reason
    assert rig.ctl.supervisor.counters["pose_ignored"] == 1
