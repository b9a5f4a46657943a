"""ament_python package hexaglide_kinematics: everything is declared in setup.cfg (metadata, console scripts into
lib/hexaglide_kinematics for `ros2 run`, the package's config/ into share/hexaglide_kinematics)."""
from setuptools import setup

setup()
