"""Continuity of the sea model's setpoint stream and the compensation's robustness to one-cycle command impulses:
the causes of the multi-process loop's divergence (docs/sea_model.md "Continuity").

* each message is a fresh prediction; with a new aero input it disagrees with the previous one where they overlap,
  and the controller (which reproduces the sampled positions exactly) turns the step into an acceleration impulse;
  the blend makes each message start where the previous one says the rig is (pose, rate, acceleration);
* a step of the prediction delay D is a pose step v dD: D follows its target slew-limited;
* a late SYNC cycle gives a one-cycle acceleration impulse in the controller's 50 Hz command stream: the
  compensation takes the interval-mean acceleration (twist difference), which counts its area once;
* the numpy HIL loop with the controller's exact position reproduction diverges without the blend and runs with it.
"""
from dataclasses import replace

import numpy as np
import pytest

from hexaglide_hil.sea.inertial_compensation import IntervalAccel
from hexaglide_hil.sea.loop_sim import HilLoopSim
from hexaglide_hil.sea.sea_model import SeaModel, SeaModelConfig, load_sea_config
from hexaglide_hil.sea.setpoint_shapes import trajectory_at, twist_to_rpy_rates
from hexaglide_kinematics import load_robot


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _stream(blend: float, n: int = 40):
    """Messages of a sea model whose aero input changes every message (as a measured wrench does)."""
    cfg = SeaModelConfig(wave_kind="regular", wave_height=4.0, wave_period=10.0, wave_ramp_time=0.0,
                         aero_ramp_time=0.0, blend_time=blend, delay_mode="fixed", delay_fixed=0.05)
    sea = SeaModel(cfg)
    sea.delay = 0.05
    rng = np.random.default_rng(0)
    out = []
    for k in range(n):
        sea.set_aero(np.array([2.4, 0, 0, 0, 4.2, 0]) + rng.normal(0, [0.3, 0.3, 0.3, 0.5, 0.5, 0.5]), sea.t)
        sea.advance_to(sea.t + 0.01)
        b = sea.setpoints()
        out.append((b.t + b.t_offsets, *twist_to_rpy_rates(b.poses, b.twists, b.accels)))
    return out


def _steps(stream):
    """Per message: |pose|, |rate|, |acceleration| difference (rpy space) of message k+1 at its stamp against message
    k sampled there (quintic Hermite, as the controller interpolates)."""
    d = []
    for (t0, p0, v0, a0), (t1, p1, v1, a1) in zip(stream[:-1], stream[1:]):
        p, v, a = trajectory_at(t1[:1], t0, p0, v0, a0)
        d.append([np.abs(p[0] - p1[0]).max(), np.abs(v[0] - v1[0]).max(), np.abs(a[0] - a1[0]).max()])
    return np.array(d)


def test_blend_makes_messages_continuous():
    fresh = _steps(_stream(0.0))
    blended = _steps(_stream(0.2))
    print(f"message-to-message step, fresh prediction: pose {fresh[:, 0].max():.2e}, rate {fresh[:, 1].max():.2e}, "
          f"accel {fresh[:, 2].max():.2e}; blended: {blended[:, 0].max():.2e}, {blended[:, 1].max():.2e}, "
          f"{blended[:, 2].max():.2e}")
    assert fresh[:, 1].max() > 1e-4                 # the fresh predictions disagree (the cause)
    assert blended[:, 0].max() < 1e-9 and blended[:, 1].max() < 1e-7 and blended[:, 2].max() < 1e-5


def test_blend_converges_to_the_prediction():
    """Without new input the blended stream becomes the plain prediction again (the correction decays)."""
    cfg = SeaModelConfig(wave_kind="regular", wave_height=4.0, wave_period=10.0, wave_ramp_time=0.0,
                         aero_ramp_time=0.0, blend_time=0.2)
    sea = SeaModel(cfg)
    sea.delay = 0.05
    sea.set_aero(np.array([2.4, 0, 0, 0, 4.2, 0]), 0.0)
    sea.advance_to(1.0)
    sea.setpoints()
    for _ in range(100):                 # a step of the aero input, held 1 s
        sea.set_aero(np.array([2.8, 0, 0, 0, 4.6, 0]), sea.t)
        sea.advance_to(sea.t + 0.01)
        b = sea.setpoints()
    plain, _, _ = sea.tcp_at(b.t + sea.delay + b.t_offsets)
    # what remains is the prediction's own message-to-message jitter (states interpolated between model steps)
    assert np.abs(b.poses - plain).max() < 2e-5


def test_delay_follows_its_target_slew_limited():
    cfg = SeaModelConfig(wave_kind="none", aero_ramp_time=0.0, delay_slew=0.005)
    sea = SeaModel(cfg)
    assert sea.delay == pytest.approx(0.02)
    sea.delay_target = 0.07
    for _ in range(101):                 # 1 s of 100 Hz messages
        sea.advance_to(sea.t + 0.01)
        sea.setpoints()
    assert sea.delay == pytest.approx(0.025, abs=1e-4)
    fast = SeaModel(replace(cfg, delay_slew=0.0))
    fast.delay_target = 0.07
    fast.setpoints()
    assert fast.delay == pytest.approx(0.07)


def test_interval_accel_counts_a_one_cycle_impulse_once():
    """A smooth motion plus one 4 ms cycle of -5 rad/s^2 (the catch-up after a late SYNC), sampled every 20 ms as the
    controller's command stream: the sampled acceleration (what the compensation interpolated) is -5 for 20 ms; the
    interval mean is the impulse's area / 20 ms."""
    dt, a_imp = 0.004, -5.0
    t = np.arange(0.0, 1.0, dt)
    acc = 0.3 * np.sin(2 * np.pi * 0.8 * t)
    k_imp = 126                                          # the impulse cycle, sampled by the 20 ms stream
    acc[k_imp] += a_imp
    vel = np.concatenate([[0.0], np.cumsum(acc[1:] * dt)])
    est = IntervalAccel()
    for k in range(0, t.size, 5):
        est.add(t[k], np.array([0, 0, 0, 0, vel[k], 0]))
    mid = 0.5 * (t[125] + t[130])                       # the sampled interval that holds the impulse
    got = est.at(mid)[4]
    assert got == pytest.approx(a_imp * dt / 0.02 + 0.3 * np.sin(2 * np.pi * 0.8 * mid), abs=0.05)
    # a smooth stream: the interval mean is the acceleration at the midpoint to O(dt^2)
    smooth = IntervalAccel()
    for tk in np.arange(0.0, 1.0, 0.02):
        smooth.add(tk, np.full(6, 0.01 * np.sin(2 * np.pi * 0.8 * tk) / (2 * np.pi * 0.8)))
    tq = 0.503
    assert smooth.at(tq)[0] == pytest.approx(0.01 * np.cos(2 * np.pi * 0.8 * tq), rel=0.01)
    assert smooth.at(5.0) is None


@pytest.mark.parametrize("blend", [0.2, 0.0])
def test_numpy_loop_with_exact_position_reproduction(robot, blend):
    """The numpy HIL loop with the controller as it is (sampled positions reproduced on the SYNC grid, the rig's
    acceleration their differences, the balance sampling the last cycle): with the blend it runs like the loop of
    the analysis; with a fresh prediction per message it diverges (the supervisor's force guard stops it)."""
    cfg = replace(load_sea_config(), aero_ramp_time=3.0, blend_time=blend)
    sea = SeaModel(cfg, force_check=lambda p, tw, a: float(np.max(np.abs(robot.inverse_dynamics(p, tw, a)))) / 1000.0)
    rec = HilLoopSim(sea, robot, balance_noise=(0.02, 0.02), seed=1, reproduce_positions=True).run(20.0)
    print(f"blend {blend}: mode {sea.mode} {sea.diverged_reason}; pitch std last 5 s "
          f"{np.degrees(rec.rig_pose[rec.t > 15, 4].std()):.3f} deg")
    if blend > 0:
        assert sea.mode == "running" and sea.supervisor.state == "watching"
    else:
        assert sea.mode != "running"
