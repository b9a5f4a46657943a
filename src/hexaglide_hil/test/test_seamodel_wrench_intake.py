"""WrenchIntake (sea/wrench_intake.py, no ROS): which state compensates a balance sample, the wait for its command,
the hold when the rig is not tracking, the interval-mean acceleration, the clip."""
import numpy as np
import pytest

from hexaglide_hil.sea.inertial_compensation import InertialCompensator, RigidPayload
from hexaglide_hil.sea.wrench_intake import IntakeConfig, WrenchIntake
from hexaglide_kinematics import load_robot

HOME = np.array([0.0, 0.0, 0.98, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def payload():
    return RigidPayload.from_robot(load_robot())


def _intake(payload, **kw):
    return WrenchIntake(InertialCompensator.from_payload(payload), IntakeConfig(**kw))


def _heave(t):
    """A heave oscillation: pose, twist, accel at t."""
    w = 2 * np.pi * 0.64
    pose, tw, ac = HOME.copy(), np.zeros(6), np.zeros(6)
    pose[2] += 0.005 * np.sin(w * t)
    tw[2] = 0.005 * w * np.cos(w * t)
    ac[2] = -0.005 * w * w * np.sin(w * t)
    return pose, tw, ac


def test_command_state_removes_the_payload_and_the_sample_waits_for_it(payload):
    it = _intake(payload)
    thrust = np.array([2.45, 0, 0, 0, 4.16, 0])
    for k in range(21):                                   # 50 Hz command stream up to 0.40 s, rig tracking it
        t = 0.02 * k
        it.add_command(t, *_heave(t))
        it.add_measured(t, _heave(t)[0])
    tw_ = 0.39                                            # a sample between the last two commands, one after them
    it.add_wrench(tw_, payload.balance_wrench(*_heave(tw_)) + thrust)
    it.add_wrench(0.41, payload.balance_wrench(*_heave(0.41)) + thrust)
    out = it.process(0.412)
    assert len(out) == 1 and out[0][0] == "apply" and it.source == "command"      # the second waits
    np.testing.assert_allclose(out[0][2], thrust, atol=2e-3)
    it.add_command(0.42, *_heave(0.42))
    out = it.process(0.415)
    assert len(out) == 1 and it.source == "command"
    np.testing.assert_allclose(out[0][2], thrust, atol=2e-3)


def test_not_tracking_holds_the_last_tracked_input(payload):
    it = _intake(payload)
    for k in range(10):
        it.add_command(0.02 * k, HOME, np.zeros(6), np.zeros(6))
        it.add_measured(0.02 * k, HOME + np.array([0.01, 0, 0, 0, 0, 0]))      # 10 mm off its command
    it.add_wrench(0.1, payload.balance_wrench(HOME, np.zeros(6), np.zeros(6)))
    out = it.process(0.2)
    assert out == [("hold", None)] and it.source == "held (rig not tracking its command)" and it.n_held == 1


def test_own_setpoints_without_controller_streams_and_the_clip(payload):
    it = _intake(payload, aero_limit=(1.0, 1.0, 1.0, 1.0, 1.0, 1.0))
    it.add_setpoint(0.1, HOME, np.zeros(6), np.zeros(6))
    it.add_wrench(0.1, payload.balance_wrench(HOME, np.zeros(6), np.zeros(6)) + np.array([5.0, 0, 0, 0, 0, 0]))
    out = it.process(0.1)
    assert it.source == "own_setpoints" and out[0][2][0] == pytest.approx(1.0) and it.n_clipped == 1


def test_a_one_cycle_impulse_in_the_command_is_counted_once(payload):
    """The command stream sampled a one-cycle pitch impulse (-5.5 rad/s^2; the velocity after it is back): the
    sampled acceleration would be subtracted for the whole 20 ms, the interval mean is small."""
    it = _intake(payload)
    for k in range(10):
        t = 0.02 * k
        ac = np.zeros(6)
        if k == 5:
            ac[4] = -5.5
        it.add_command(t, HOME, np.zeros(6), ac)
        it.add_measured(t, HOME)
    it.add_wrench(0.1, payload.balance_wrench(HOME, np.zeros(6), np.zeros(6)))
    out = it.process(0.2)
    assert abs(out[0][2][4]) < 0.05          # the 5.5 rad/s^2 x ~16 kg m^2 would leave ~90 N m


def test_spike_gate_holds_an_isolated_outlier_and_follows_a_real_step(payload):
    it = _intake(payload)
    for k in range(40):
        it.add_command(0.02 * k, HOME, np.zeros(6), np.zeros(6))
        it.add_measured(0.02 * k, HOME)
    w0 = payload.balance_wrench(HOME, np.zeros(6), np.zeros(6))
    base = np.array([2.45, 0, 0, 0, 4.16, 0])
    spike = np.array([-9.0, 0, 9.0, 0, -13.0, 0])          # a controller glitch's residual
    got = []
    for k, extra in enumerate([0, 0, spike, 0, 0, [1.0, 0, 0, 0, 10.0, 0], [1.0, 0, 0, 0, 10.0, 0], 0]):
        it.add_wrench(0.1 + 0.01 * k, w0 + base + np.asarray(extra, dtype=float))
        got += [r[2] for r in it.process(0.8)]
    got = np.array(got)
    np.testing.assert_allclose(got[2], base, atol=1e-9)                 # the spike: the last accepted value
    assert it.n_spikes == 3              # the spike, and the first sample of each real step (up, and back down)
    np.testing.assert_allclose(got[6], base + [1.0, 0, 0, 0, 10.0, 0], atol=1e-9)   # the step, its second sample


def test_rig_not_on_the_sea_models_setpoints_holds(payload):
    """The controller soft-starts onto the stream (or stops, holds): its command is not the sea model's setpoint,
    the compensation residual of that transient is not aero load -> held until the rig is on the setpoints."""
    it = _intake(payload)
    off = HOME + np.array([0, 0, 0, 0, 0.014, 0])           # the stream is 0.8 deg away from the rig
    for k in range(10):
        it.add_command(0.02 * k, HOME, np.zeros(6), np.zeros(6))
        it.add_measured(0.02 * k, HOME)
        it.add_published(0.02 * k, off)
    w = payload.balance_wrench(HOME, np.zeros(6), np.zeros(6))
    it.add_wrench(0.1, w)
    assert it.process(0.2) == [("hold", None)] and it.source == "held (rig not on the sea model's setpoints)"
    for k in range(10, 20):
        it.add_command(0.02 * k, HOME, np.zeros(6), np.zeros(6))
        it.add_measured(0.02 * k, HOME)
        it.add_published(0.02 * k, HOME)                    # on the setpoints again
    it.add_wrench(0.3, w)
    out = it.process(0.4)
    assert out[0][0] == "apply" and it.source == "command"
