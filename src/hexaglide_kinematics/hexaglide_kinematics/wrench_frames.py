"""Balance wrenches between the frames a WrenchStamped can carry (docs/ros_interfaces.md, "Frames").

A geometry_msgs/WrenchStamped holds force and moment in the axes of ``header.frame_id``, the moment about that
frame's origin. The balance between platform and payload measures in ``hexaglide_platform`` (about the TCP,
platform axes); the sea model and the inertial compensation want the wrench at the TCP in base axes.
"""
from __future__ import annotations

import numpy as np

from . import names
from . import rotations as rot


def tcp_wrench_in_base(frame_id: str, wrench: np.ndarray, pose: np.ndarray, prefix: str = "") -> np.ndarray:
    """(6,) force and moment about the TCP in base axes from a wrench given in ``frame_id`` (base or platform
    frame, optionally with the rig's frame prefix) at TCP pose ``pose``; ValueError for any other frame."""
    w = np.asarray(wrench, dtype=float)
    pose = np.asarray(pose, dtype=float)
    if frame_id == prefix + names.PLATFORM_FRAME:
        R = rot.rpy_to_matrix(pose[3:6])
        return np.concatenate([R @ w[:3], R @ w[3:]])
    if frame_id == prefix + names.BASE_FRAME:
        return np.concatenate([w[:3], w[3:] - np.cross(pose[:3], w[:3])])
    raise ValueError(f"wrench frame {frame_id!r}: expected {prefix + names.BASE_FRAME!r} or "
                     f"{prefix + names.PLATFORM_FRAME!r}")
