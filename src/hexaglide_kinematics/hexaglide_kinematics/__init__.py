"""Hexaglide 6-PUS physics core (plain numpy, no ROS).

Public API::

    from hexaglide_kinematics import load_robot
    robot = load_robot()            # config/hexaglide.yaml
    lam = robot.ik(pose)            # pose (..., 6): x, y, z [m], roll, pitch, yaw [rad]
"""
from .configio import ConfigError, find_config, load_yaml  # noqa: F401
from .model import RobotModel, load_robot  # noqa: F401
