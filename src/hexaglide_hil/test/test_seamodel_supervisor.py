"""Runtime protection of the closed loop (no ROS): the energy-flow supervisor, the loop account, the jerk-limited
stop, and the supervisor keeping the rig safe in an injected unstable loop (20 % payload error, doubled delay)."""
import math
from dataclasses import replace

import numpy as np
import pytest

from hexaglide_hil.sea.floater import load_floater
from hexaglide_hil.sea.inertial_compensation import RigidPayload
from hexaglide_hil.sea.loop_timing import default_timing
from hexaglide_hil.sea.loop_sim import HilLoopSim, RigTiming
from hexaglide_hil.sea.loop_supervisor import LoopStatus, LoopSupervisor, SupervisorConfig
from hexaglide_hil.sea.sea_model import SeaModel, SeaModelConfig
from hexaglide_kinematics import load_robot
from hexaglide_kinematics.configio import ConfigError


@pytest.fixture(scope="module")
def oc4():
    return load_floater()


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _drive(sup, dof, zeta_loop, amp, grow=0.0, forcing=0.0, seconds=600.0, dt=0.05):
    """Feed the supervisor one DoF oscillating at its natural frequency (full scale) with amplitude
    amp * exp(grow omega t) and an aero input F = -2 zeta_loop omega M v + forcing (a force in phase with v, scaled
    like the damping force)."""
    m = sup.mass[dof]
    omega = sup.omega_n[dof]
    for k in range(int(seconds / dt)):
        t = k * dt
        a_env = amp * math.exp(grow * omega * t)
        v = np.zeros(6)
        a = np.zeros(6)
        f = np.zeros(6)
        v[dof] = a_env * omega * math.cos(omega * t)
        a[dof] = -a_env * omega * omega * math.sin(omega * t)
        f[dof] = -2 * zeta_loop * omega * m * v[dof] + forcing * 2 * omega * m * v[dof]
        sup.observe(v, a, f)


def test_energy_watch_measures_the_loop_damping_and_damps_a_pumped_mode(oc4):
    """Roll pumped by the aero feedback (the loop takes 4 % of critical, the motion grows): the estimate is the
    loop's damping, the supervisor adds damping to roll and says why."""
    sup = LoopSupervisor(SupervisorConfig(), oc4, dt_full=0.05, scale=75.0)
    own = sup.zeta_model[3] + sup.zeta_stab[3]
    _drive(sup, 3, zeta_loop=-0.04, amp=0.002, grow=0.04 - own)
    print(f"roll: loop damping {100 * sup.zeta_loop[3]:+.3f} %, own {100 * own:.3f} %, growth {sup.growth[3]:.1f}, "
          f"added {100 * sup.zeta_sup[3]:.2f} %: {sup.reason}")
    assert sup.zeta_loop[3] == pytest.approx(-0.04, abs=0.003)
    assert sup.state == "damping" and "roll" in sup.reason and "pumped" in sup.reason and not sup.stop_reason
    # restores the roll's own damping: adds what the loop takes (here own < min_damping)
    assert sup.zeta_sup[3] == pytest.approx(0.04, abs=0.01)
    assert np.all(sup.zeta_sup[[0, 1, 2, 4, 5]] == 0)
    f = sup.damping_force(np.array([0, 0, 0, 1.0, 0, 0]))
    assert f[3] == pytest.approx(-2 * sup.zeta_sup[3] * sup.omega_n[3] * sup.mass[3])


@pytest.mark.parametrize("case", ["aero damping", "stationary forced", "forced build-up", "small"])
def test_energy_watch_leaves_physical_aero_alone(oc4, case):
    """Dissipative aero (pitch), an aero force driving a stationary response (the input power equals what the DoF
    dissipates), the decelerating build-up of a forced response from rest, and motion below min_amplitude: no
    damping is added."""
    sup = LoopSupervisor(SupervisorConfig(), oc4, dt_full=0.05, scale=75.0)
    own = sup.zeta_model[3] + sup.zeta_stab[3]
    if case == "aero damping":
        _drive(sup, 4, zeta_loop=0.3, amp=0.02)
        assert sup.zeta_loop[4] == pytest.approx(0.3, abs=0.02)
    elif case == "stationary forced":
        _drive(sup, 3, zeta_loop=0.0, amp=0.01, forcing=own)     # supplies exactly what roll dissipates
        assert sup.zeta_loop[3] == pytest.approx(-own, abs=0.003)
    elif case == "forced build-up":
        m, w, dt = sup.mass[3], sup.omega_n[3], 0.05
        zeta = own
        x = xd = 0.0
        f0 = 2 * zeta * w * m * w * 0.01                           # resonant force for 0.01 rad steady amplitude
        for k in range(int(1500 / dt)):                             # semi-implicit oscillator from rest
            f = f0 * math.cos(w * k * dt)
            xdd = (f - 2 * zeta * w * m * xd - m * w * w * x) / m
            xd += dt * xdd
            x += dt * xd
            v = np.zeros(6)
            a = np.zeros(6)
            ff = np.zeros(6)
            v[3], a[3], ff[3] = xd, xdd, f
            sup.observe(v, a, ff)
    else:
        _drive(sup, 3, zeta_loop=-0.05, amp=2e-4)                # below min_amplitude: not judged
        assert math.isnan(sup.zeta_loop[3])
    assert not np.any(sup.zeta_sup) and sup.state == "watching" and not sup.stop_reason, sup.reason


def test_energy_watch_stops_when_the_loop_takes_more_than_it_may_add(oc4):
    cfg = SupervisorConfig(max_damping=0.05, growth_stop=8.0)
    sup = LoopSupervisor(cfg, oc4, dt_full=0.05, scale=75.0)
    _drive(sup, 3, zeta_loop=-0.3, amp=1e-3, grow=0.05, seconds=500.0)
    print("stop:", sup.stop_reason)
    assert sup.state == "stopping" and "roll" in sup.stop_reason and "keeps growing" in sup.stop_reason
    assert sup.zeta_sup[3] == pytest.approx(0.05)


def test_force_guard(oc4):
    sup = LoopSupervisor(SupervisorConfig(force_warn=0.6, force_stop=0.75), oc4, dt_full=0.05, scale=75.0)
    sup.observe_forces(0.65)
    sup.observe(np.zeros(6), np.zeros(6), np.zeros(6))
    assert not sup.stop_reason and "65 %" in sup.reason
    sup.observe_forces(0.8)
    assert sup.state == "stopping" and "force" in sup.stop_reason and "80 %" in sup.stop_reason
    assert sup.force_ratio_max == pytest.approx(0.8)


def test_supervisor_config_errors_name_the_key():
    cfg = SupervisorConfig.from_mapping({"supervisor.max_damping": 0.2, "supervisor.min_amplitude": [0.002, 0.003]},
                                        "x.yaml")
    assert cfg.max_damping == 0.2 and cfg.min_amplitude == (0.002, 0.003)
    with pytest.raises(ConfigError, match="supervisor.force_warn"):
        SupervisorConfig.from_mapping({"supervisor.force_warn": 0.9, "supervisor.force_stop": 0.7}, "x.yaml")
    with pytest.raises(ConfigError, match="supervisor.min_damping"):
        SupervisorConfig.from_mapping({"supervisor.min_damping": -1}, "x.yaml")
    with pytest.raises(ConfigError, match="stabilization.damping_ratio"):
        SeaModelConfig.from_mapping({"stabilization": {"damping_ratio": [0, 0, 0, 2.0, 0, 0]}})


def test_loop_status_accounts_closed_time_and_why_it_opened():
    st = LoopStatus()
    st.update(0.0, False, "no balance wrench yet")
    st.update(1.0, False, "no balance wrench yet")
    assert st.state == "waiting" and st.closed_s == 0.0 and st.openings == 0
    st.update(2.0, True)
    st.update(12.0, True)
    assert st.state == "closed" and st.closed_s == pytest.approx(10.0) and st.first_closed_t == 2.0
    assert st.update(13.0, False, "safe stop: supervisor: roll ...")
    st.update(15.0, False, "safe stop: stopped")
    s = st.status()
    assert s["loop_state"] == "open" and s["loop_openings"] == "1"
    assert s["loop_closed_s"] == "11.00" and s["loop_open_s"] == "2.00"
    assert s["loop_open_reason"] == "safe stop: supervisor: roll ..."     # the reason it opened, not a later one
    assert float(s["loop_closed_fraction"]) == pytest.approx(11 / 13, abs=1e-4)


def test_safe_stop_brakes_jerk_limited_from_the_current_motion(oc4):
    """A stop while the setpoint moves: pose, twist and accel continue from the last published point, the jerk stays
    within limits.stop_jerk, the motion comes to rest, holds, then ramps to the mean pose."""
    cfg = SeaModelConfig(wave_kind="regular", wave_height=6.0, wave_period=10.0, wave_ramp_time=0.0,
                         aero_enabled=False, delay_mode="off", points=1, stop_jerk=(2.0, 5.0), safe_stop_brake=0.5,
                         safe_stop_hold=0.2, safe_stop_time=1.0)
    sea = SeaModel(cfg, floater=oc4)
    for _ in range(300):
        sea.step()
        b = sea.setpoints(sea.t)
    p0, v0, a0 = b.poses[0].copy(), b.twists[0].copy(), b.accels[0].copy()
    t0 = b.t
    assert np.abs(v0[:3]).max() > 1e-3                   # moving
    sea.trigger_safe_stop("test")
    tb = sea._brake[0]
    times = t0 + np.arange(0, 1000) * 0.002
    poses, twists, accels = sea._stop_ramp(times)
    assert np.allclose(poses[0], p0) and np.allclose(twists[0], v0) and np.allclose(accels[0], a0)
    jerk = np.diff(accels, axis=0) / 0.002
    brake = times[1:] < t0 + tb
    assert np.abs(jerk[brake][:, :3]).max() <= 2.0 * 1.01 and np.abs(jerk[brake][:, 3:]).max() <= 5.0 * 1.01
    rest = (times >= t0 + tb) & (times < t0 + tb + cfg.safe_stop_hold)
    assert np.abs(twists[rest]).max() < 1e-9
    assert np.all(np.abs(np.diff(poses, axis=0)).max(axis=0) < 0.01)       # continuous
    end = sea._stop_ramp(np.array([t0 + tb + cfg.safe_stop_hold + cfg.safe_stop_time + 0.01]))[0]
    assert np.allclose(end, cfg.mean_pose) and sea.mode == "stopped"


def _injected_loop(oc4, robot, eps: float, delay_factor: float, supervised: bool, duration: float):
    """The HIL loop (numpy stand-in rig, balance noise) with a compensation (1 + eps) x the payload and the rig's
    delays x delay_factor while the compensation's timing and the prediction stay at their nominal values (an
    unmeasured delay: the worst case of the analysis)."""
    cfg = SeaModelConfig(wave_kind="jonswap", wave_hs=4.0, wave_tp=10.0, wave_seed=2, wave_components=80,
                         wave_ramp_time=40.0, aero_ramp_time=3.0, points=2, horizon=0.02,
                         blend_time=0.0,        # the analysis' loop (plain prediction), outside its safe region
                         supervisor=replace(SupervisorConfig(), settle_time=5.0, enabled=supervised))
    sea = SeaModel(cfg, floater=oc4, force_check=lambda p, tw, a: float(
        np.max(np.abs(robot.inverse_dynamics(p, tw, a)))) / 1000.0)
    nominal = RigTiming()
    sim = HilLoopSim(sea, robot, rig=nominal.scaled(delay_factor),
                     comp_payload=RigidPayload.from_robot(robot).scaled(1.0 + eps),
                     comp_shift=nominal.servo_lag + nominal.balance_delay,
                     # the nominal measured prediction (loop_analysis rig timing)
                     prediction=default_timing("rig", cfg).resolved(cfg.filter_delay).prediction,
                     balance_noise=(0.02, 0.02), seed=1)
    rec = sim.run(duration)
    force = np.nan_to_num(rec.slider_force[:, 1], nan=np.inf)
    roll = np.abs(rec.x_full[:, 3])
    print(f"eps {eps:+.0%}, delay x{delay_factor:g}, supervised {supervised}: events {rec.events}; peak slider force "
          f"{force.max():.0f} N; roll max {math.degrees(roll.max()):.3f} deg, last 10 s "
          f"{math.degrees(roll[rec.t > duration - 10].max()):.3f} deg")
    return rec, force, roll


def test_injected_payload_error_and_doubled_delay_the_supervisor_damps(oc4, robot):
    """20 % payload-inertia error (compensation heavier) and the delays doubled: outside the analysis' safe region
    (test_seamodel_loop_analysis.py). The lateral modes grow out of the balance noise; the supervisor finds the loop
    pumping them, adds damping and says why; the motion decays again, far from the force clamp. Without it the roll
    keeps growing."""
    rec, force, roll = _injected_loop(oc4, robot, 0.2, 2.0, True, 110.0)
    damp = [(t, e) for t, e in rec.events if e.startswith("supervisor damping")]
    assert damp and "pumped energy" in damp[0][1]
    assert force.max() < 800.0                      # below 80 % of drives.max_force
    last = roll[rec.t > 100.0].max()
    assert last < 0.5 * roll.max()                  # decaying again after the damping engaged
    rec_u, _, roll_u = _injected_loop(oc4, robot, 0.2, 2.0, False, 110.0)
    assert roll_u[rec_u.t > 100.0].max() > 3.0 * last


@pytest.mark.parametrize("supervised", [True, False])
def test_injected_runaway_is_stopped_before_the_force_clamp(oc4, robot, supervised):
    """A compensation 50 % heavier than the payload: the effective floater inertia goes negative in roll and pitch
    and the loop runs away within seconds, during the ramp-in. The force guard (predicted slider forces of the
    published setpoints) stops feeding motion, jerk-limited, before the rig's forces reach 80 % of
    drives.max_force; without the supervisor they reach the 1000 N clamp region and the model diverges."""
    rec, force, _ = _injected_loop(oc4, robot, 0.5, 1.0, supervised, 30.0)
    if supervised:
        stop = [e for _, e in rec.events if e.startswith("mode safe_stop")]
        assert stop and "predicted slider force" in stop[0]
        assert force.max() < 800.0
        assert rec.mode[-1] in ("safe_stop", "stopped")
    else:   # the floater runs away: the slider forces reach the clamp region, the model diverges
        assert force.max() >= 900.0 and any("diverged" in e for _, e in rec.events)


def test_injected_error_on_the_controllers_path_stops_before_the_clamp(robot):
    """The same injection (compensation 20 % heavier, rig delays doubled, timing and prediction frozen) on the path of
    the multi-process loop: the default configuration (6-point messages with the continuity blend) and the rig as the
    controller drives it (sampled positions reproduced on the SYNC grid, accelerations their differences, the
    balance sampling the last cycle; loop_sim reproduce_positions). Pitch runs away within seconds (outside the
    analysed eps range); the force guard stops jerk-limited at 75 % predicted and says why, the slider forces stay
    below 80 % of drives.max_force; without the supervisor the model diverges."""
    from hexaglide_hil.sea.sea_model import load_sea_config

    def run(supervised):
        cfg = replace(load_sea_config(), wave_hs=4.0, wave_seed=2, wave_components=80, wave_ramp_time=40.0,
                      aero_ramp_time=3.0, supervisor=replace(SupervisorConfig(), settle_time=5.0, enabled=supervised))
        sea = SeaModel(cfg, force_check=lambda p, tw, a: float(
            np.max(np.abs(robot.inverse_dynamics(p, tw, a)))) / 1000.0)
        nominal = RigTiming()
        sim = HilLoopSim(sea, robot, rig=nominal.scaled(2.0), comp_payload=RigidPayload.from_robot(robot).scaled(1.2),
                         comp_shift=nominal.servo_lag + nominal.balance_delay,
                         prediction=default_timing("rig", cfg).resolved(cfg.filter_delay).prediction,
                         balance_noise=(0.02, 0.02), seed=1, reproduce_positions=True)
        rec = sim.run(30.0)
        force = np.nan_to_num(rec.slider_force[:, 1], nan=np.inf)
        print(f"supervised {supervised}: {sea.mode} ({sea.diverged_reason}); peak slider force {force.max():.0f} N")
        return sea, rec, force

    sea, rec, force = run(True)
    assert sea.mode in ("safe_stop", "stopped")
    assert "predicted slider force" in sea.diverged_reason and sea.supervisor.state == "stopping"
    assert force.max() < 800.0
    assert any(e.startswith("supervisor stopping") for _, e in rec.events)
    sea_u, _, force_u = run(False)
    assert "diverged" in sea_u.diverged_reason or force_u.max() > 1000.0
