"""Dynamics of the physics core: Merlet (3.1-3.29) and full rigid-body models, forward dynamics, energy."""
import numpy as np
import pytest

from hexaglide_kinematics import load_robot
from hexaglide_kinematics import rotations as rot

ROBOT = load_robot()


def trajectory(t, seed):
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.5, 3.0, 6)
    amp = np.array([0.25, 0.12, 0.1, 0.12, 0.12, 0.15]) * rng.uniform(0.5, 1.0, 6)
    ph = rng.uniform(0, 2 * np.pi, 6)
    t = np.asarray(t, dtype=float)[..., None]
    q = ROBOT.home_pose + amp * np.sin(w * t + ph)
    qd, qdd = amp * w * np.cos(w * t + ph), -amp * w * w * np.sin(w * t + ph)
    om = rot.omega_from_rpy_rates(q[..., 3:], qd[..., 3:])
    omd = rot.omega_dot_from_rpy(q[..., 3:], qd[..., 3:], qdd[..., 3:])
    return q, np.concatenate([qd[..., :3], om], -1), np.concatenate([qdd[..., :3], omd], -1)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_power_balance_of_the_full_model(seed):
    """sum tau_i lamd_i + W . S-dot = d(KE + PE)/dt on random smooth trajectories (relative error <= 1e-6)."""
    h = 1e-4
    t = np.linspace(0.1, 5.0, 25)
    wrench = np.array([20.0, -10.0, 5.0, 3.0, -2.0, 1.0])
    total = lambda s: np.add(*ROBOT.energy(*trajectory(s, seed)[:2]))  # noqa: E731
    dE = (total(t - 2 * h) - 8 * total(t - h) + 8 * total(t + h) - total(t + 2 * h)) / (12 * h)
    q, tw, ac = trajectory(t, seed)
    tau = ROBOT.inverse_dynamics(q, tw, ac, wrench=wrench)
    power = np.sum(tau * ROBOT.ik_velocity(q, tw), -1) + tw @ wrench
    scale = np.abs(power).max()
    assert np.abs(power - dE).max() <= 1e-6 * scale


def test_forward_dynamics_inverts_inverse_dynamics():
    q, tw, ac = trajectory(np.linspace(0, 4, 30), 7)
    wrench = np.array([5.0, 1.0, -3.0, 0.5, 0.2, -0.1])
    lam, lamd, lamdd = ROBOT.slider_state(q, tw, ac)
    tau = ROBOT.inverse_dynamics(q, tw, ac, wrench=wrench)
    res = ROBOT.forward_dynamics_detail(lam, lamd, tau, wrench=wrench, guess=q)
    np.testing.assert_allclose(res.lamdd, lamdd, atol=1e-9)
    np.testing.assert_allclose(res.accel, ac, atol=1e-9)
    np.testing.assert_allclose(res.pose, q, atol=1e-10)
    single = ROBOT.forward_dynamics(lam[3], lamd[3], tau[3], wrench=wrench, guess=q[3])
    np.testing.assert_allclose(single, lamdd[3], atol=1e-9)


def test_merlet_and_full_agree_when_leg_and_slider_masses_vanish():
    q, tw, ac = trajectory(np.linspace(0, 4, 50), 11)
    wrench = np.array([3.0, -4.0, 10.0, 1.0, 2.0, -0.5])
    massless = ROBOT.with_masses(slider_scale=0.0, leg_scale=0.0)
    full = massless.inverse_dynamics(q, tw, ac, model="full", wrench=wrench)
    merlet = massless.inverse_dynamics(q, tw, ac, model="merlet", wrench=wrench)
    np.testing.assert_allclose(merlet, full, atol=1e-9 * np.abs(full).max())


def test_single_pose_inverse_dynamics_equals_batch():
    q, tw, ac = trajectory(np.linspace(0, 3, 20), 12)
    batch = ROBOT.inverse_dynamics(q, tw, ac)
    for i in range(len(q)):
        np.testing.assert_allclose(ROBOT.inverse_dynamics(q[i], tw[i], ac[i]), batch[i], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(ROBOT.inverse_dynamics_detail(q, tw, ac).tau, batch, atol=1e-9)


def test_static_equilibrium_at_home_carries_the_weight():
    """At rest the vertical reactions balance the total weight (sliders + legs + platform + payload)."""
    zero = np.zeros(6)
    d = ROBOT.inverse_dynamics_detail(ROBOT.home_pose, zero, zero)
    m_total = ROBOT.slider_mass.sum() + ROBOT.leg_mass.sum() + ROBOT.platform.mass + ROBOT.payload.mass
    # vertical: rail reactions carry everything (tau is horizontal for x rails)
    assert d.rail_force[:, 1].sum() == pytest.approx(m_total * 9.81, rel=1e-12)
    assert d.rail_force[:, 0].sum() == pytest.approx(0.0, abs=1e-9)
    assert d.tau.sum() == pytest.approx(0.0, abs=1e-9)                      # no net x force
    # mirror symmetry of the architecture at the symmetric home pose (the payload COM lies in the xz plane)
    np.testing.assert_allclose(d.tau[:3], d.tau[::-1][:3], rtol=1e-12)
    np.testing.assert_allclose(d.ujoint_force_norm, d.platform_joint_force_norm, rtol=0.2)


def test_external_wrench_enters_like_an_applied_load():
    zero = np.zeros(6)
    F = np.array([0, 0, -100.0, 0, 0, 0])
    # a downward force at the TCP is equivalent to 100 N / g more payload mass at the TCP
    base = ROBOT.inverse_dynamics(ROBOT.home_pose, zero, zero)
    loaded = ROBOT.inverse_dynamics(ROBOT.home_pose, zero, zero, wrench=F)
    heavier = ROBOT.inverse_dynamics(ROBOT.home_pose, zero, zero, wrench=2 * F)
    np.testing.assert_allclose(heavier - loaded, loaded - base, rtol=1e-9)


def test_balance_wrench_is_the_payload_weight_at_rest_and_removes_inertia():
    zero = np.zeros(6)
    w = ROBOT.balance_wrench(ROBOT.home_pose, zero, zero)
    assert w[2] == pytest.approx(-ROBOT.payload.mass * 9.81)
    aero = np.array([12.0, 0, 0, 0, 20.4, 0])
    w2 = ROBOT.balance_wrench(ROBOT.home_pose, zero, zero, aero_wrench=aero)
    np.testing.assert_allclose(w2 - w, aero)
    # full model: adding the balance wrench of the payload to a payload-free robot reproduces tau
    q, tw, ac = trajectory(np.linspace(0, 2, 10), 4)
    bare = ROBOT.without_payload()
    np.testing.assert_allclose(bare.inverse_dynamics(q, tw, ac, wrench=ROBOT.balance_wrench(q, tw, ac)),
                               ROBOT.inverse_dynamics(q, tw, ac), atol=1e-9)
    wp = ROBOT.balance_wrench(q, tw, ac, frame="platform")
    R = rot.rpy_to_matrix(q[:, 3:])
    np.testing.assert_allclose(np.einsum("nij,nj->ni", R, wp[:, :3]), ROBOT.balance_wrench(q, tw, ac)[:, :3],
                               atol=1e-12)


def test_thesis_3_4_claim_leg_mass_and_inertia_barely_matter():
    """Thesis 3.4 (Table 3-3 motion, x = 0.5 sin(2 pi 0.7 t)): quantify the legs' share of the joint forces.

    U-joint force magnitude with and without leg mass and inertia (Table 4-2 masses, prototype payload). Measured on
    this model: chain 1, the chain of thesis Fig. 3-2, changes its peak by 4.5 % (RMS 4.1 %): the thesis' claim holds
    there. The longer legs do not bear it out as well: chain 2 changes by 15 %, chain 3 by 10 %.
    """
    f, w = 0.7, 2 * np.pi * 0.7
    t = np.linspace(0, 2 / f, 801)
    q = np.tile(ROBOT.home_pose, (len(t), 1))
    tw, ac = np.zeros_like(q), np.zeros_like(q)
    q[:, 0], tw[:, 0], ac[:, 0] = 0.5 * np.sin(w * t), 0.5 * w * np.cos(w * t), -0.5 * w * w * np.sin(w * t)
    with_legs = ROBOT.inverse_dynamics_detail(q, tw, ac).ujoint_force_norm
    no_legs = ROBOT.with_masses(leg_scale=0.0).inverse_dynamics_detail(q, tw, ac).ujoint_force_norm
    rel_peak = np.abs(with_legs.max(0) - no_legs.max(0)) / with_legs.max(0)
    rel_rms = np.sqrt(np.mean((with_legs - no_legs) ** 2, 0)) / np.sqrt(np.mean(with_legs ** 2, 0))
    np.testing.assert_allclose(rel_peak[:3], rel_peak[::-1][:3], rtol=1e-9)      # mirror symmetry 1-6, 2-5, 3-4
    assert 0.03 < rel_peak[0] < 0.06 and 0.03 < rel_rms[0] < 0.06                # chain 1: ~4.5 %
    assert rel_peak[1] < 0.2 and rel_peak[2] < 0.2                               # chains 2, 3: 15 %, 10 %
    # the Merlet model (massless sliders, legs as normal inertial forces) departs further: 18 % of peak tau
    tau_full = ROBOT.inverse_dynamics(q, tw, ac)
    tau_merlet = ROBOT.inverse_dynamics(q, tw, ac, model="merlet")
    assert 0.1 < np.abs(tau_full - tau_merlet).max() / np.abs(tau_full).max() < 0.3


def test_rough_mass_set_loads_and_differs():
    rough = load_robot("hexaglide_rough.yaml")
    assert rough.mass_set == "rough" and rough.payload.mass == 0.0
    np.testing.assert_allclose(rough.leg_length, ROBOT.leg_length)
    zero = np.zeros(6)
    assert not np.allclose(rough.inverse_dynamics(ROBOT.home_pose, zero, zero),
                           ROBOT.inverse_dynamics(ROBOT.home_pose, zero, zero))
