"""visualization_msgs/MarkerArray of the Hexaglide for Foxglove/RViz: rails, sliders, legs, platform and payload."""
from __future__ import annotations

import numpy as np

from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from hexaglide_kinematics import rotations as rot
from hexaglide_kinematics.names import BASE_FRAME
from hexaglide_kinematics.robot import Robot



def _pt(v) -> Point:
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _color(r: float, g: float, b: float, a: float = 1.0) -> ColorRGBA:
    return ColorRGBA(r=r, g=g, b=b, a=a)


def _quat(R: np.ndarray) -> Quaternion:
    q = rot.matrix_to_quat(R)
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def _marker(stamp, ns: str, mid: int, mtype: int, color: ColorRGBA, scale=(0.01, 0.01, 0.01)) -> Marker:
    m = Marker()
    m.header.frame_id = BASE_FRAME
    m.header.stamp = stamp
    m.ns = ns
    m.id = mid
    m.type = mtype
    m.action = Marker.ADD
    m.pose.orientation.w = 1.0
    m.scale = Vector3(x=float(scale[0]), y=float(scale[1]), z=float(scale[2]))
    m.color = color
    return m


def robot_markers(robot: Robot, lam: np.ndarray, pose: np.ndarray, stamp) -> MarkerArray:
    """Markers of the robot at slider positions ``lam`` and platform pose ``pose`` (FK of ``lam``)."""
    lam = np.asarray(lam, dtype=float)
    pose = np.asarray(pose, dtype=float)
    R = rot.rpy_to_matrix(pose[3:6])
    p = pose[:3]
    A0 = robot.a + lam[:, None] * robot.u                 # U-joint centres on the rails
    B = p + robot.b_body @ R.T                             # spherical-joint centres
    arr = MarkerArray()

    rails = _marker(stamp, "rails", 0, Marker.LINE_LIST, _color(0.5, 0.5, 0.5), (0.015, 0, 0))
    for i in range(robot.n):
        rails.points += [_pt(robot.a[i] + robot.lam_min[i] * robot.u[i]), _pt(robot.a[i] + robot.lam_max[i] * robot.u[i])]
    arr.markers.append(rails)

    for i in range(robot.n):
        s = _marker(stamp, "sliders", i, Marker.CUBE, _color(0.1, 0.4, 0.9), (0.12, 0.08, 0.05))
        s.pose = Pose(position=_pt(A0[i]), orientation=Quaternion(w=1.0))
        arr.markers.append(s)

    legs = _marker(stamp, "legs", 0, Marker.LINE_LIST, _color(0.9, 0.6, 0.1), (0.03, 0, 0))
    for i in range(robot.n):
        legs.points += [_pt(A0[i]), _pt(B[i])]
    arr.markers.append(legs)

    plat = _marker(stamp, "platform", 0, Marker.TRIANGLE_LIST, _color(0.2, 0.7, 0.3, 0.8), (1, 1, 1))
    for i in range(1, robot.n - 1):
        plat.points += [_pt(B[0]), _pt(B[i]), _pt(B[i + 1])]
    arr.markers.append(plat)
    tcp = _marker(stamp, "platform", 1, Marker.SPHERE, _color(1.0, 0.1, 0.1), (0.04, 0.04, 0.04))
    tcp.pose.position = _pt(p)
    arr.markers.append(tcp)

    for k, body in enumerate(robot.payload_bodies):
        # the uniform box with the body's mass and principal inertia (a^2 = 6 (Iy + Iz - Ix) / m, ...)
        m_b = float(body.mass)
        if m_b <= 0.0:
            continue
        I = np.diag(np.asarray(body.inertia, dtype=float))
        dims = [np.sqrt(max(6.0 * (I[(j + 1) % 3] + I[(j + 2) % 3] - I[j]) / m_b, 1e-4)) for j in range(3)]
        m = _marker(stamp, "payload", k, Marker.CUBE, _color(0.8, 0.8, 0.9, 0.9), dims)
        m.pose = Pose(position=_pt(p + R @ np.asarray(body.com, dtype=float)), orientation=_quat(R))
        arr.markers.append(m)
    return arr
