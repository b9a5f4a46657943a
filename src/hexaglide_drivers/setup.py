"""ament_python package hexaglide_drivers: everything is declared in setup.cfg (metadata, console scripts into
lib/hexaglide_drivers for `ros2 run`, the package's config/ into share/hexaglide_drivers)."""
from setuptools import setup

setup()
