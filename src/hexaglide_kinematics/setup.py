"""ament_python package hexaglide_kinematics; executables land in lib/hexaglide_kinematics for `ros2 run`, the package's config/
(and launch/) in share/hexaglide_kinematics (listed in setup.cfg)."""
from setuptools import find_packages, setup

setup(
    name='hexaglide_kinematics',
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hexaglide HIL team',
    maintainer_email='hexaglide@example.com',
    description='Hexaglide 6-PUS physics core: robot model, IK/FK, Jacobians, limits, Merlet and full rigid-body dynamics, Chapter-4 design study.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'design_study = hexaglide_kinematics.design_study:main',
            'ik_solver = hexaglide_kinematics.ik_node:main',
            'hexaglide_urdf = hexaglide_kinematics.description:main',
        ],
    },
)
