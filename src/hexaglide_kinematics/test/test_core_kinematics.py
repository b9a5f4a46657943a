"""Kinematics of the physics core: rotations, IK (2.4-2.8), Jacobian (2.13-2.18), acceleration (2.19), FK, limits."""
import numpy as np
import pytest

from hexaglide_kinematics import load_robot
from hexaglide_kinematics import rotations as rot
from hexaglide_kinematics.kinematics import FKError, chain_state

ROBOT = load_robot()
SPAN = np.array([0.45, 0.28, 0.22, np.radians(15), np.radians(15), np.radians(15)])


def random_poses(n, seed=0, span=SPAN):
    rng = np.random.default_rng(seed)
    poses = ROBOT.home_pose + rng.uniform(-1, 1, (n, 6)) * span
    return poses[ROBOT.check(poses).ok]


def smooth_trajectory(t, seed=3):
    """Pose, twist (v, omega) and acceleration (a, omega-dot) of a multi-sine trajectory, analytic."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.5, 2.0, 6)
    amp = np.array([0.2, 0.12, 0.1, 0.12, 0.12, 0.15])
    ph = rng.uniform(0, 2 * np.pi, 6)
    t = np.asarray(t, dtype=float)[..., None]
    q = ROBOT.home_pose + amp * np.sin(w * t + ph)
    qd = amp * w * np.cos(w * t + ph)
    qdd = -amp * w * w * np.sin(w * t + ph)
    om = rot.omega_from_rpy_rates(q[..., 3:], qd[..., 3:])
    omd = rot.omega_dot_from_rpy(q[..., 3:], qd[..., 3:], qdd[..., 3:])
    return q, np.concatenate([qd[..., :3], om], -1), np.concatenate([qdd[..., :3], omd], -1)


def test_rotation_conventions_and_round_trips():
    rng = np.random.default_rng(1)
    rpy = rng.uniform(-1.2, 1.2, (500, 3))
    R = rot.rpy_to_matrix(rpy)
    a, b, g = rpy[0]
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    Ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    Rz = np.array([[np.cos(g), -np.sin(g), 0], [np.sin(g), np.cos(g), 0], [0, 0, 1]])
    np.testing.assert_allclose(R[0], Rz @ Ry @ Rx, atol=1e-15)
    np.testing.assert_allclose(rot.matrix_to_rpy(R), rpy, atol=1e-12)
    q = rot.rpy_to_quat(rpy)
    np.testing.assert_allclose(rot.quat_to_matrix(q), R, atol=1e-14)
    np.testing.assert_allclose(np.abs(np.sum(rot.matrix_to_quat(R) * q, -1)), 1.0, atol=1e-12)
    np.testing.assert_allclose(rot.quat_to_rpy(q), rpy, atol=1e-12)
    v = rng.normal(size=(100, 3))
    np.testing.assert_allclose(rot.matrix_to_rotvec(rot.rotvec_to_matrix(v * 0.5)), v * 0.5, atol=1e-12)
    w = rng.normal(size=3)
    np.testing.assert_allclose(rot.rotate(rpy, w), R @ w, atol=1e-14)                 # R v without forming R
    np.testing.assert_allclose(rot.rotate(rpy, v[0]), R @ v[0], atol=1e-14)


def test_omega_from_rpy_rates_matches_dR_dt():
    """Omega = dR/dt R^T (eq. B.14) against central differences of R."""
    rng = np.random.default_rng(2)
    rpy, rates = rng.uniform(-1, 1, (50, 3)), rng.normal(size=(50, 3))
    h = 1e-6
    dR = (rot.rpy_to_matrix(rpy + h * rates) - rot.rpy_to_matrix(rpy - h * rates)) / (2 * h)
    Om = dR @ np.swapaxes(rot.rpy_to_matrix(rpy), -1, -2)
    om = rot.omega_from_rpy_rates(rpy, rates)
    np.testing.assert_allclose(Om, rot.skew(om), atol=1e-8)
    np.testing.assert_allclose(rot.rpy_rates_from_omega(rpy, om), rates, atol=1e-12)
    acc = rng.normal(size=(50, 3))
    omd_fd = (rot.omega_from_rpy_rates(rpy + h * rates, rates + h * acc)
              - rot.omega_from_rpy_rates(rpy - h * rates, rates - h * acc)) / (2 * h)
    np.testing.assert_allclose(rot.omega_dot_from_rpy(rpy, rates, acc), omd_fd, atol=1e-7)


def test_ik_home_is_zero_and_table_2_2_geometry():
    np.testing.assert_allclose(ROBOT.ik(ROBOT.home_pose), 0.0, atol=1e-15)
    # eq. 2.7 residual: |d - lambda u| = l for random poses
    poses = random_poses(200)
    cs = chain_state(ROBOT, ROBOT.data, poses)
    np.testing.assert_allclose(np.linalg.norm(cs.e, axis=-1), np.broadcast_to(ROBOT.leg_length, cs.lam.shape),
                               atol=1e-12)


def test_fk_of_ik_round_trip_1000_poses():
    poses = random_poses(1400, seed=5)
    assert len(poses) >= 1000
    lam = ROBOT.ik(poses)
    res = ROBOT.fk_solve(lam)                                    # cold, from home
    assert res.converged.all()
    assert np.abs(res.pose[:, :3] - poses[:, :3]).max() <= 1e-9
    assert np.abs(res.pose[:, 3:] - poses[:, 3:]).max() <= 1e-9
    # the single-pose (Python float) path gives the same answer
    for i in range(0, 1000, 97):
        np.testing.assert_allclose(ROBOT.fk(lam[i]), poses[i], atol=1e-9)


def test_fk_warm_start_converges_in_few_iterations():
    poses = random_poses(50, seed=6)
    lam = ROBOT.ik(poses)
    guess = poses + 1e-3
    res = ROBOT.fk_solve(lam, guess)
    assert res.converged.all() and res.iterations <= 4
    assert np.all(res.residual <= 1e-12)
    single = ROBOT.fk_solve(lam[0], guess[0])
    assert bool(single.converged) and single.iterations <= 4


def test_fk_reports_non_convergence():
    with pytest.raises(FKError):
        ROBOT.fk(np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0]))     # legs pulled apart: no assembly exists
    res = ROBOT.fk_solve(np.array([[0.0] * 6, [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]]))
    assert res.converged.tolist() == [True, False]


def test_velocity_and_acceleration_maps_against_finite_differences():
    t = np.linspace(0.0, 6.0, 40)
    h = 1e-5
    q, tw, ac = smooth_trajectory(t)
    lam_fd = (ROBOT.ik(smooth_trajectory(t + h)[0]) - ROBOT.ik(smooth_trajectory(t - h)[0])) / (2 * h)
    np.testing.assert_allclose(ROBOT.ik_velocity(q, tw), lam_fd, atol=1e-7)
    lamd_fd = (ROBOT.ik_velocity(*smooth_trajectory(t + h)[:2]) - ROBOT.ik_velocity(*smooth_trajectory(t - h)[:2])) / (2 * h)
    np.testing.assert_allclose(ROBOT.ik_acceleration(q, tw, ac), lamd_fd, atol=1e-6)
    # eq. 2.19 in matrix form: J^-1 S-dd + d(J^-1)/dt S-d
    Jd = (ROBOT.jacobian_inv(smooth_trajectory(t + h)[0]) - ROBOT.jacobian_inv(smooth_trajectory(t - h)[0])) / (2 * h)
    lhs = np.einsum("...ij,...j->...i", ROBOT.jacobian_inv(q), ac) + np.einsum("...ij,...j->...i", Jd, tw)
    np.testing.assert_allclose(ROBOT.ik_acceleration(q, tw, ac), lhs, atol=1e-6)
    # inverse maps
    np.testing.assert_allclose(ROBOT.twist_from_sliders(q, ROBOT.ik_velocity(q, tw)), tw, atol=1e-10)
    np.testing.assert_allclose(ROBOT.accel_from_sliders(q, tw, ROBOT.ik_acceleration(q, tw, ac)), ac, atol=1e-9)


def test_single_pose_path_equals_batch_path():
    poses = random_poses(60, seed=8)
    rng = np.random.default_rng(9)
    tw, ac = rng.normal(size=poses.shape), rng.normal(size=poses.shape)
    for i in range(len(poses)):
        np.testing.assert_allclose(ROBOT.ik(poses[i]), ROBOT.ik(poses[i:i + 1])[0], atol=1e-14)
        np.testing.assert_allclose(ROBOT.jacobian_inv(poses[i]), ROBOT.jacobian_inv(poses[i:i + 1])[0], atol=1e-13)
        np.testing.assert_allclose(ROBOT.slider_state(poses[i], tw[i], ac[i]),
                                   [x[0] for x in ROBOT.slider_state(poses[i:i + 1], tw[i:i + 1], ac[i:i + 1])],
                                   atol=1e-12)


def test_batch_dimensions_are_preserved():
    poses = random_poses(60, seed=10)[:24].reshape(4, 6, 6)
    assert ROBOT.ik(poses).shape == (4, 6, 6)
    assert ROBOT.jacobian_inv(poses).shape == (4, 6, 6, 6)
    assert ROBOT.inverse_dynamics(poses, np.zeros(6), np.zeros(6)).shape == (4, 6, 6)
    assert ROBOT.check(poses).ok.shape == (4, 6)


def test_table_2_3_motion_laws_give_smooth_slider_motion_inside_the_stroke():
    f = 0.7
    t = np.linspace(0, 2 / f, 2001)
    w = 2 * np.pi * f
    for law in (1, 2):
        pose = np.tile(ROBOT.home_pose, (len(t), 1))
        twist, accel = np.zeros_like(pose), np.zeros_like(pose)
        if law == 1:
            pose[:, 0] = 0.5 * np.sin(w * t)
            twist[:, 0] = 0.5 * w * np.cos(w * t)
            accel[:, 0] = -0.5 * w * w * np.sin(w * t)
        else:
            pose[:, 1] = 0.3 * np.sin(w * t)
            twist[:, 1] = 0.3 * w * np.cos(w * t)
            accel[:, 1] = -0.3 * w * w * np.sin(w * t)
            yaw_amp = np.radians(15)
            pose[:, 5] = yaw_amp * np.sin(w * t)
            twist[:, 5] = yaw_amp * w * np.cos(w * t)        # yaw rate about fixed z = omega_z
            accel[:, 5] = -yaw_amp * w * w * np.sin(w * t)
        lam, lamd, lamdd = ROBOT.slider_state(pose, twist, accel)
        assert np.all(np.isfinite(lam))
        assert ROBOT.check(pose).ok.all(), ROBOT.check(pose).summary()
        assert np.all(lam > ROBOT.lam_min) and np.all(lam < ROBOT.lam_max)
        assert np.abs(lamd).max() < ROBOT.v_max.min() and np.abs(lamdd).max() < ROBOT.a_max.min()
        dt = t[1] - t[0]
        # smooth: the sampled velocity integrates to the position and the position has no jumps
        np.testing.assert_allclose(np.diff(lam, axis=0), 0.5 * (lamd[1:] + lamd[:-1]) * dt, atol=1e-6)
        if law == 1:
            # pure x translation: every slider follows x exactly (rails along x)
            np.testing.assert_allclose(lam, pose[:, [0] * 6], atol=1e-12)


def test_check_reports_which_limit_and_by_how_much():
    home = ROBOT.home_pose
    rep = ROBOT.check(home)
    assert rep.ok and rep.violations == []
    far = home + np.array([1.5, 0, 0, 0, 0, 0])               # x beyond the 1 m stroke minus margin
    rep = ROBOT.check(far)
    assert not rep.ok
    names = {(v.name, v.chain) for v in rep.violations}
    assert ("stroke_high", "slider_1") in names
    v = next(v for v in rep.violations if v.name == "stroke_high" and v.chain == "slider_1")
    assert v.excess == pytest.approx(1.5 - (ROBOT.lam_max[0] - ROBOT.slider_margin), abs=1e-9)
    unreachable = home + np.array([0, 0, 1.0, 0, 0, 0])
    rep = ROBOT.check(unreachable)
    assert any(v.name == "reach" for v in rep.violations)
    tilted = home + np.array([0, 0, 0, np.radians(60), 0, 0])
    rep = ROBOT.check(tilted)
    assert not rep.ok and {"ujoint", "platform_joint"} & {v.name for v in rep.violations}
    assert not ROBOT.check(np.array([np.nan, 0, 1, 0, 0, 0])).ok


def test_passive_joints_clearance_and_conditioning_values():
    uj, pj = ROBOT.passive_joint_angles(ROBOT.home_pose)
    np.testing.assert_allclose(uj, 0.0, atol=1e-7)
    np.testing.assert_allclose(pj, 0.0, atol=1e-7)
    pose = ROBOT.home_pose + np.array([0, 0, 0, 0, 0, np.radians(10)])
    uj, pj = ROBOT.passive_joint_angles(pose)
    assert np.all(pj > 0) and np.all(uj > 0)
    d = ROBOT.leg_distances(ROBOT.home_pose)
    assert d.shape == (15,) and d.min() > ROBOT.min_leg_distance
    cond = ROBOT.jacobian_condition(ROBOT.home_pose)
    assert 1.0 < cond < ROBOT.max_jacobian_condition
