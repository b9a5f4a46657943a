"""ament_python package hexaglide_drivers; executables land in lib/hexaglide_drivers for `ros2 run`, the package's config/
(and launch/) in share/hexaglide_drivers (listed in setup.cfg)."""
from setuptools import find_packages, setup

setup(
    name='hexaglide_drivers',
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hexaglide HIL team',
    maintainer_email='hexaglide@example.com',
    description='CANopen CiA 402 master for the six belt-drive servo drives of the Hexaglide, unit scaling, bus-load budget, the canopen_driver lifecycle node and the mock_drives plant.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'canopen_driver = hexaglide_drivers.driver_node:main',
            'mock_drives = hexaglide_drivers.mock_node:main',
            'can_hub = hexaglide_drivers.hub:main',
        ],
    },
)
