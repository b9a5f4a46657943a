"""ament_python package hexaglide_hil: everything is declared in setup.cfg (metadata, console scripts into
lib/hexaglide_hil for `ros2 run`, the package's config/ into share/hexaglide_hil)."""
from setuptools import setup

setup()
