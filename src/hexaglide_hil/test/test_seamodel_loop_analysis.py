"""Linear stability analysis of the closed HIL loop (hexaglide_hil.sea.loop_analysis): the default configuration's
margins, where it finds instability, and its agreement with the time-domain loop."""
import math
from dataclasses import replace

import numpy as np
import pytest

from hexaglide_hil.sea.floater import load_floater
from hexaglide_hil.sea.inertial_compensation import RigidPayload
from hexaglide_hil.sea.loop_analysis import (LoopPlant, delay_margin, error_range, gain_margin, poles,
                                             spectral_radius)
from hexaglide_hil.sea.loop_timing import LoopTiming, default_timing
from hexaglide_hil.sea.loop_analysis_cli import main
from hexaglide_hil.sea.loop_sim import HilLoopSim, RigTiming
from hexaglide_hil.sea.loop_supervisor import SupervisorConfig
from hexaglide_hil.sea.sea_model import SeaModel, load_sea_config
from hexaglide_kinematics import load_robot


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def plant(robot):
    """The default configuration (config/sea_model.yaml)."""
    return LoopPlant.build(load_sea_config(), robot=robot)


@pytest.mark.parametrize("profile", ["rig", "session"])
def test_default_configuration_has_2x_gain_and_delay_margin(plant, profile):
    """config/sea_model.yaml on the rig's 4 ms SYNC and in the simulated session (10 ms SYNC, mock balance): stable,
    gain margin >= 2, delay margin >= 2 with the compensation's timing and the prediction frozen (an unmeasured
    delay), and a payload compensation error of +-10 % (2 x the identification target of 5 %) inside."""
    timing = default_timing(profile)
    t = timing.resolved(plant.filter_delay)
    assert spectral_radius(plant, t) < 1.0
    gm = gain_margin(plant, t)
    dm = delay_margin(plant, timing, frozen=True)
    lo, hi = error_range(plant, t, limit=0.5)
    print(f"{profile}: loop delay {1e3 * t.loop_delay:.1f} ms, gain margin {gm:.2f}, delay margin {dm:.2f} (frozen), "
          f"payload error {100 * lo:+.1f} .. {100 * hi:+.1f} %")
    assert gm >= 2.0 and dm >= 2.0
    assert lo <= -0.10 and hi >= 0.10


@pytest.mark.parametrize("profile", ["rig", "session"])
def test_payload_error_20_percent_with_doubled_delay_is_outside(plant, profile):
    """A 20 % payload-inertia error with the loop delay doubled (estimates frozen): outside the safe region (the test
    of the supervisor injects it in the time-domain loop); a 20 % error alone at the nominal delay too."""
    timing = default_timing(profile)
    t2 = timing.scaled(2.0, plant.filter_delay, frozen=True)
    r_over = spectral_radius(plant, t2, 0.2)
    r_under = spectral_radius(plant, t2, -0.2)
    r1 = spectral_radius(plant, timing.resolved(plant.filter_delay), 0.2)
    print(f"{profile}: spectral radius at 2x delay: eps +20 % {r_over:.6f}, -20 % {r_under:.6f}; at 1x +20 % {r1:.6f}")
    assert r1 > 1.0
    if profile == "rig":
        assert r_over > 1.0 and r_under > 1.0
    else:   # the session's longer servo + balance lag: frozen and doubled, the timing error adds damping to +20 %
        assert r_under > 1.0
    eps = 0.2 if r_over > 1.0 else -0.2
    p = poles(plant, t2, eps, count=3)
    print(f"  least damped at eps {eps:+.0%}: {p[0].dof} {p[0].freq_hz:.3f} Hz, {100 * p[0].damping:+.2f} %")
    assert p[0].damping < 0 and p[0].dof in ("roll", "yaw", "sway", "pitch")


def test_the_filter_and_the_stabilization_are_what_make_the_margins(robot):
    """Without the aero low-pass the loop is unstable near the model's Nyquist frequency (the compensation
    interpolates the 50 Hz command stream); without the 2 % lateral stabilization a payload error of 5 % makes the
    lightly damped roll (0.3 % of its own) unstable."""
    base = load_sea_config()
    timing = default_timing("rig")
    p_nofilter = LoopPlant.build(replace(base, aero_filter_hz=0.0), robot=robot)
    t = timing.resolved(p_nofilter.filter_delay)
    assert spectral_radius(p_nofilter, t) > 1.0
    top = poles(p_nofilter, t, count=1)[0]
    print(f"no filter: least damped pole {top.dof} {top.freq_hz:.1f} Hz, damping {100 * top.damping:+.2f} %")
    assert top.freq_hz > 20.0
    p_nostab = LoopPlant.build(replace(base, stabilization_damping=np.zeros(6)), robot=robot)
    t = timing.resolved(p_nostab.filter_delay)
    assert spectral_radius(p_nostab, t) < 1.0
    assert spectral_radius(p_nostab, t, 0.05) > 1.0 or spectral_radius(p_nostab, t, -0.05) > 1.0


def test_poles_match_the_time_domain_loop(robot):
    """A lightly damped configuration (no stabilization) with a 10 % payload error: the analysis' least damped pole
    (roll) has the frequency and growth the time-domain loop (sea model + stand-in rig + balance, numpy) shows,
    within 10 % in frequency and 0.6 % of critical in damping."""
    floater = load_floater()
    floater = floater.with_changes(damping_quadratic=np.zeros(6))     # the analysis is linear
    cfg = replace(load_sea_config(), wave_kind="none", aero_ramp_time=0.0, stabilization_damping=np.zeros(6),
                  supervisor=replace(SupervisorConfig(), enabled=False), points=2, horizon=0.02,
                  blend_time=0.0)       # the analysis models the plain prediction (no continuity blend)
    rig = RigTiming()
    timing = replace(LoopTiming.from_rig(rig), comp_shift=rig.servo_lag + rig.balance_delay)
    plant = LoopPlant.build(cfg, floater=floater, robot=robot)
    t = timing.resolved(plant.filter_delay)
    roll = [p for p in poles(plant, t, 0.1, count=12) if p.dof == "roll"][0]
    sea = SeaModel(cfg, floater=floater)
    sea.model.state[6 + 3] = 0.002                                  # a roll kick [rad/s, full scale]
    sim = HilLoopSim(sea, robot, rig=rig, comp_payload=RigidPayload.from_robot(robot).scaled(1.1),
                     comp_shift=t.comp_shift, prediction=t.prediction, forces=False)
    rec = sim.run(40.0)
    x = rec.x_full[:, 3]
    tt = rec.t
    sel = tt > 5.0
    # zero crossings -> frequency; log of the peak envelope -> growth rate
    zc = tt[sel][1:][np.diff(np.sign(x[sel])) != 0]
    f_sim = 0.5 / np.mean(np.diff(zc))
    peaks = [(tt[sel][i], abs(x[sel][i])) for i in range(1, sel.sum() - 1)
             if abs(x[sel][i]) >= abs(x[sel][i - 1]) and abs(x[sel][i]) >= abs(x[sel][i + 1])]
    pt = np.array(peaks)
    sigma = np.polyfit(pt[:, 0], np.log(pt[:, 1]), 1)[0]
    zeta_sim = -sigma / (2 * math.pi * f_sim)
    print(f"roll pole: analysis {roll.freq_hz:.4f} Hz, damping {100 * roll.damping:+.3f} %; time domain "
          f"{f_sim:.4f} Hz, {100 * zeta_sim:+.3f} %")
    assert f_sim == pytest.approx(roll.freq_hz, rel=0.10)
    assert zeta_sim == pytest.approx(roll.damping, abs=0.006)


def test_cli_prints_the_margins(capsys):
    assert main(["--profile", "rig", "--timing", "balance_delay=0.002"]) == 0
    out = capsys.readouterr().out
    assert "gain margin" in out and "delay margin" in out and "stable payload compensation error" in out
