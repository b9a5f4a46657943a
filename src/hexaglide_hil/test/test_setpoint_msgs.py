"""Round trips and conventions of hexaglide_hil.setpoint_msgs."""
import math

import numpy as np
import pytest

from hexaglide_hil import setpoint_msgs as sm
from hexaglide_hil.setpoint_msgs import (make_pose_stamped, make_trajectory, parse_trajectory,
                                         pose_stamped_to_pose, pose_to_quat)


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def _quat_matrix(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _random_setpoints(k, seed=1):
    rng = np.random.default_rng(seed)
    P = np.column_stack([rng.uniform(-0.5, 0.5, (k, 2)), rng.uniform(0.8, 1.2, k),
                         rng.uniform(-1.2, 1.2, (k, 3))])
    return P, rng.normal(size=(k, 6)), rng.normal(size=(k, 6))


def test_quaternion_matches_rz_ry_rx():
    P, _, _ = _random_setpoints(50)
    for p in P:
        q = pose_to_quat(p)
        assert abs(np.linalg.norm(q) - 1) < 1e-12
        R = _rz(p[5]) @ _ry(p[4]) @ _rx(p[3])
        np.testing.assert_allclose(_quat_matrix(q), R, atol=1e-12)


def test_single_axis_quaternions_follow_ros_xyzw_order():
    a = 0.3
    np.testing.assert_allclose(pose_to_quat([0, 0, 0, a, 0, 0]), [math.sin(a / 2), 0, 0, math.cos(a / 2)], atol=1e-15)
    np.testing.assert_allclose(pose_to_quat([0, 0, 0, 0, a, 0]), [0, math.sin(a / 2), 0, math.cos(a / 2)], atol=1e-15)
    np.testing.assert_allclose(pose_to_quat([0, 0, 0, 0, 0, a]), [0, 0, math.sin(a / 2), math.cos(a / 2)], atol=1e-15)


def test_trajectory_round_trip():
    P, V, A = _random_setpoints(7)
    t = np.array([0.0, 0.004, 0.008, 0.012, 0.02, 0.05, 0.1])
    stamp = 1_765_000_000_123_456_789
    msg = make_trajectory(stamp, "hexaglide_base", t, P, V, A)
    assert msg.joint_names == ["hexaglide_platform"]
    assert msg.header.frame_id == "hexaglide_base"
    assert msg.header.stamp.sec == 1_765_000_000 and msg.header.stamp.nanosec == 123_456_789
    assert len(msg.points) == 7
    pt = msg.points[3]
    assert pt.velocities[0].angular.y == pytest.approx(V[3, 4])   # twist.angular = omega
    assert pt.accelerations[0].angular.z == pytest.approx(A[3, 5])  # accel.angular = omega-dot
    s, f, t2, P2, V2, A2 = parse_trajectory(msg)
    assert s == stamp and f == "hexaglide_base"
    np.testing.assert_allclose(t2, t, atol=1e-9)
    np.testing.assert_allclose(P2, P, atol=1e-12)
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(A2, A)


def test_trajectory_survives_serialization():
    from rclpy.serialization import deserialize_message, serialize_message
    from trajectory_msgs.msg import MultiDOFJointTrajectory
    P, V, A = _random_setpoints(3, seed=5)
    msg = make_trajectory(42, "hexaglide_base", [0.0, 0.01, 0.02], P, V, A)
    back = deserialize_message(serialize_message(msg), MultiDOFJointTrajectory)
    _, _, t, P2, V2, A2 = parse_trajectory(back)
    np.testing.assert_allclose(P2, P, atol=1e-12)
    np.testing.assert_array_equal(V2, V)


def test_single_point_accepts_flat_rows_and_negative_offsets():
    p = np.array([0.1, -0.2, 1.0, 0.01, 0.02, 0.03])
    msg = make_trajectory(0, "hexaglide_base", [-0.0125], p, np.zeros(6), np.ones(6))
    assert msg.points[0].time_from_start.sec == -1
    _, _, t, P, V, A = parse_trajectory(msg)
    assert t[0] == pytest.approx(-0.0125)
    np.testing.assert_allclose(P[0], p, atol=1e-12)
    np.testing.assert_array_equal(A[0], np.ones(6))


def test_pose_stamped_round_trip():
    P, _, _ = _random_setpoints(20, seed=3)
    for p in P:
        msg = make_pose_stamped(5, "hexaglide_base", p)
        assert msg.header.frame_id == "hexaglide_base"
        np.testing.assert_allclose(pose_stamped_to_pose(msg), p, atol=1e-12)


def test_unnormalised_quaternion_is_normalised_and_zero_is_nan():
    msg = make_pose_stamped(0, "hexaglide_base", [0, 0, 1, 0, 0, 0.4])
    q = msg.pose.orientation
    q.x, q.y, q.z, q.w = 3 * q.x, 3 * q.y, 3 * q.z, 3 * q.w
    assert pose_stamped_to_pose(msg)[5] == pytest.approx(0.4)
    q.x = q.y = q.z = q.w = 0.0
    assert np.all(np.isnan(pose_stamped_to_pose(msg)[3:]))


def test_bad_values_come_back_as_nan_not_exceptions():
    P = np.array([[np.nan, 0, 1, 0, 0, 0]])
    msg = make_trajectory(0, "hexaglide_base", [0.0], P, np.full((1, 6), np.inf), np.zeros((1, 6)))
    _, _, _, P2, V2, _ = parse_trajectory(msg)
    assert np.isnan(P2[0, 0]) and np.all(np.isinf(V2))


def test_missing_velocities_filled():
    msg = make_trajectory(0, "hexaglide_base", [0.0], np.array([0, 0, 1, 0, 0, 0.0]), np.zeros(6), np.zeros(6))
    msg.points[0].velocities = []
    msg.points[0].accelerations = []
    _, _, _, _, V, A = parse_trajectory(msg)
    assert np.all(np.isnan(V)) and np.all(np.isnan(A))
    _, _, _, _, V, _ = parse_trajectory(msg, fill_missing=0.0)
    assert np.all(V == 0)


def test_structural_errors_raise():
    msg = make_trajectory(0, "hexaglide_base", [0.0], np.array([0, 0, 1, 0, 0, 0.0]), np.zeros(6), np.zeros(6))
    msg.joint_names = ["a", "b"]
    with pytest.raises(ValueError, match="joint_names"):
        parse_trajectory(msg)
    msg.joint_names = ["hexaglide_platform"]
    msg.points[0].transforms = []
    with pytest.raises(ValueError, match="transforms"):
        parse_trajectory(msg)
    msg.points = []
    with pytest.raises(ValueError, match="at least one point"):
        parse_trajectory(msg)
    with pytest.raises(ValueError, match="shape"):
        make_trajectory(0, "hexaglide_base", [0.0, 0.1], np.zeros((3, 6)), np.zeros((2, 6)), np.zeros((2, 6)))


def test_uses_core_rotations_when_available():
    try:
        from hexaglide_kinematics import rotations as rot
    except Exception:
        pytest.skip("hexaglide_kinematics.rotations not available yet")
    rpy = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(sm.pose_to_quat(np.r_[0, 0, 0, rpy]), rot.rpy_to_quat(rpy), atol=1e-14)
