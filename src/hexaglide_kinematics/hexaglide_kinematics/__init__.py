"""Hexaglide 6-PUS physics core (numpy + numba-compiled kernels, no ROS).

Public API::

    from hexaglide_kinematics import load_robot, warmup
    robot = load_robot()            # config/hexaglide.yaml
    warmup()                        # compile / load every kernel before a real-time loop (kernels/)
    lam = robot.ik(pose)            # pose (..., 6): x, y, z [m], roll, pitch, yaw [rad]
"""
from .configio import ConfigError, find_config, load_yaml  # noqa: F401
from .jit import kernel_status  # noqa: F401
from .model import RobotModel  # noqa: F401
from .robot import Robot, load_robot  # noqa: F401


def warmup(robot=None) -> dict:
    """Compile or load every physics-core kernel before a real-time loop (precompile.py); once per process."""
    from .precompile import warmup as _warmup
    return _warmup(robot)
