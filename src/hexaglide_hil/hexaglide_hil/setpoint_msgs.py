"""Setpoint messages shared by the setpoint sources and the controller (docs/CONTRACTS.md, "Setpoint messages").

A platform setpoint is a pose ``[x, y, z, roll, pitch, yaw]`` (m, rad, R = Rz(yaw) Ry(pitch) Rx(roll)), a twist
``[vx, vy, vz, wx, wy, wz]`` (TCP linear velocity and angular velocity omega, base frame — not Euler-angle rates) and
an acceleration ``[ax, ay, az, dwx, dwy, dwz]`` (TCP linear acceleration and omega-dot, base frame).

On the wire:

* ``trajectory_msgs/MultiDOFJointTrajectory`` on ``/hexaglide/setpoint/trajectory``: ``joint_names ==
  ['hexaglide_platform']``, ``header.frame_id == 'hexaglide_base'``, one transform / twist / accel per point;
  point ``k`` is the setpoint at ``header.stamp + time_from_start[k]`` (point 0 is the current setpoint, further
  points are a preview used to compensate the loop delay).
* ``geometry_msgs/PoseStamped`` on ``/hexaglide/setpoint/pose`` (the controller estimates velocity/acceleration).

Orientation travels as a unit quaternion (ROS order x, y, z, w). Parsing never raises on bad *values* (NaN, inf,
zero quaternion all come back as NaN so the safety supervisor rejects them); it raises ``ValueError`` on a message
whose *structure* is wrong (no points, several joints, transform count not one).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import PoseStamped, Quaternion, Transform, Twist, Vector3, WrenchStamped
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from hexaglide_kinematics.names import BASE_FRAME
from hexaglide_kinematics.rotations import quat_to_rpy, rpy_to_quat

PLATFORM_JOINT = "hexaglide_platform"
TRAJECTORY_TOPIC = "/hexaglide/setpoint/trajectory"
POSE_TOPIC = "/hexaglide/setpoint/pose"

__all__ = ["make_trajectory", "parse_trajectory", "make_pose_stamped", "pose_stamped_to_pose", "wrench_from_msg",
           "quaternion_problem", "pose_to_quat", "quat_to_pose_rpy", "stamp_to_ns", "ns_to_stamp", "duration_to_s", "s_to_duration",
           "PLATFORM_JOINT", "BASE_FRAME", "TRAJECTORY_TOPIC", "POSE_TOPIC"]


# ----------------------------------------------------------------------------------------------- time helpers
def ns_to_stamp(stamp_ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds (>= 0)."""
    stamp_ns = int(stamp_ns)
    if stamp_ns < 0:
        raise ValueError(f"stamp_ns: expected >= 0, got {stamp_ns}")
    return Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def s_to_duration(t: float) -> Duration:
    """builtin_interfaces/Duration from seconds (may be negative: sec < 0, 0 <= nanosec < 1e9)."""
    if not math.isfinite(t):
        raise ValueError(f"time offset: expected a finite number of seconds, got {t}")
    ns = int(round(t * 1e9))
    sec, nsec = divmod(ns, 1_000_000_000)
    return Duration(sec=int(sec), nanosec=int(nsec))


def duration_to_s(d: Duration) -> float:
    return float(d.sec) + 1e-9 * float(d.nanosec)


# ----------------------------------------------------------------------------------------------- orientation
def pose_to_quat(pose) -> np.ndarray:
    """(..., 4) quaternion (x, y, z, w) of the orientation part of pose(s) (..., 6)."""
    pose = np.asarray(pose, dtype=float)
    return np.asarray(rpy_to_quat(pose[..., 3:6]), dtype=float)


def quat_to_pose_rpy(q) -> np.ndarray:
    """(..., 3) roll, pitch, yaw of quaternion(s) (x, y, z, w); normalises; zero/non-finite -> NaN."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    bad = ~np.isfinite(n) | (n < 1e-9)
    with np.errstate(invalid="ignore", divide="ignore"):
        qn = np.where(bad, np.nan, q / np.where(bad, 1.0, n))
    rpy = np.asarray(quat_to_rpy(qn), dtype=float)
    return np.where(bad, np.nan, rpy)


# ----------------------------------------------------------------------------------------------- trajectory
def _rows(name: str, a, k: int) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.shape == (6,) and k == 1:
        a = a[None, :]
    if a.shape != (k, 6):
        raise ValueError(f"{name}: expected shape ({k}, 6), got {a.shape}")
    return a


def make_trajectory(stamp_ns: int, frame_id: str, t_offsets: Sequence[float], poses, twists, accels
                    ) -> MultiDOFJointTrajectory:
    """MultiDOFJointTrajectory with K points (pose, twist, accel) at header.stamp + t_offsets[k].

    ``poses``, ``twists``, ``accels``: (K, 6) arrays (a single (6,) row is accepted for K = 1).
    """
    t = np.atleast_1d(np.asarray(t_offsets, dtype=float))
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"t_offsets: expected a non-empty 1-D sequence, got shape {t.shape}")
    k = t.size
    P, V, A = _rows("poses", poses, k), _rows("twists", twists, k), _rows("accels", accels, k)
    Q = pose_to_quat(P)
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.joint_names = [PLATFORM_JOINT]
    pts = []
    for i in range(k):
        p, v, a, q = P[i].tolist(), V[i].tolist(), A[i].tolist(), Q[i].tolist()
        pt = MultiDOFJointTrajectoryPoint()
        pt.transforms = [Transform(translation=Vector3(x=p[0], y=p[1], z=p[2]),
                                   rotation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))]
        pt.velocities = [Twist(linear=Vector3(x=v[0], y=v[1], z=v[2]), angular=Vector3(x=v[3], y=v[4], z=v[5]))]
        pt.accelerations = [Twist(linear=Vector3(x=a[0], y=a[1], z=a[2]),
                                  angular=Vector3(x=a[3], y=a[4], z=a[5]))]
        pt.time_from_start = s_to_duration(float(t[i]))
        pts.append(pt)
    msg.points = pts
    return msg


def _twist_row(tw: Twist) -> list[float]:
    return [tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z]


def parse_trajectory(msg: MultiDOFJointTrajectory, fill_missing: float = np.nan
                     ) -> tuple[int, str, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Inverse of :func:`make_trajectory`: ``(stamp_ns, frame_id, t_offsets (K,), poses, twists, accels (K, 6))``.

    Points without velocities/accelerations get rows of ``fill_missing`` (NaN by default, so a consumer can tell
    "not given" from "zero" and estimate them). Raises ``ValueError`` when the structure is wrong.
    """
    if len(msg.joint_names) not in (0, 1) or (msg.joint_names and msg.joint_names[0] != PLATFORM_JOINT):
        raise ValueError(f"joint_names: expected ['{PLATFORM_JOINT}'], got {list(msg.joint_names)}")
    k = len(msg.points)
    if k == 0:
        raise ValueError("points: expected at least one point, got none")
    t = np.empty(k)
    xyz = np.empty((k, 3))
    q = np.empty((k, 4))
    V = np.full((k, 6), float(fill_missing))
    A = np.full((k, 6), float(fill_missing))
    for i, pt in enumerate(msg.points):
        if len(pt.transforms) != 1:
            raise ValueError(f"points[{i}].transforms: expected exactly 1 transform, got {len(pt.transforms)}")
        if len(pt.velocities) > 1 or len(pt.accelerations) > 1:
            raise ValueError(f"points[{i}]: expected at most 1 velocity and 1 acceleration (one joint), got "
                             f"{len(pt.velocities)} and {len(pt.accelerations)}")
        tr = pt.transforms[0]
        xyz[i] = (tr.translation.x, tr.translation.y, tr.translation.z)
        q[i] = (tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w)
        if pt.velocities:
            V[i] = _twist_row(pt.velocities[0])
        if pt.accelerations:
            A[i] = _twist_row(pt.accelerations[0])
        t[i] = duration_to_s(pt.time_from_start)
    P = np.concatenate([xyz, quat_to_pose_rpy(q)], axis=1)
    return stamp_to_ns(msg.header.stamp), msg.header.frame_id, t, P, V, A


QUATERNION_TOLERANCE = 1e-3      # |norm - 1| a setpoint's quaternion may have (tf2 warns from 1e-2)


def quaternion_problem(quats: Sequence[Quaternion]) -> str:
    """'' when every quaternion is finite and of unit norm (within QUATERNION_TOLERANCE), else what is wrong."""
    for i, q in enumerate(quats):
        n = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
        if not math.isfinite(n):
            return f"point {i}: non-finite quaternion"
        if abs(n - 1.0) > QUATERNION_TOLERANCE:
            return f"point {i}: quaternion norm {n:.6g}, expected 1 (+-{QUATERNION_TOLERANCE:g})"
    return ""


# ----------------------------------------------------------------------------------------------- pose stamped
def make_pose_stamped(stamp_ns: int, frame_id: str, pose) -> PoseStamped:
    """geometry_msgs/PoseStamped of a (6,) pose."""
    p = np.asarray(pose, dtype=float)
    if p.shape != (6,):
        raise ValueError(f"pose: expected shape (6,), got {p.shape}")
    q = pose_to_quat(p).tolist()
    msg = PoseStamped()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = float(p[0]), float(p[1]), float(p[2])
    msg.pose.orientation = Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])
    return msg


def pose_stamped_to_pose(msg: PoseStamped) -> np.ndarray:
    """(6,) pose [x, y, z, roll, pitch, yaw] of a PoseStamped (frame/stamp are the caller's to check)."""
    p, o = msg.pose.position, msg.pose.orientation
    rpy = quat_to_pose_rpy(np.array([o.x, o.y, o.z, o.w], dtype=float))
    return np.array([p.x, p.y, p.z, rpy[0], rpy[1], rpy[2]], dtype=float)


def wrench_from_msg(msg: WrenchStamped) -> np.ndarray:
    """(force, torque) (6,) of a WrenchStamped, in its header's frame."""
    f, m = msg.wrench.force, msg.wrench.torque
    return np.array([f.x, f.y, f.z, m.x, m.y, m.z], dtype=float)
