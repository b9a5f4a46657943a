"""ament_python package hexaglide_hil; executables land in lib/hexaglide_hil for `ros2 run`, the package's config/
(and launch/) in share/hexaglide_hil (listed in setup.cfg)."""
from setuptools import find_packages, setup

setup(
    name='hexaglide_hil',
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Hexaglide HIL team',
    maintainer_email='hexaglide@example.com',
    description='Hexaglide HIL sea emulator: real-time controller with safety supervisor, wave-motion setpoint sources, HIL sea model, MCAP recorder/replay/report and the session bring-up.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'controller = hexaglide_hil.control.controller_node:main',
            'sea_state = hexaglide_hil.sea.sea_state_node:main',
            'sea_model = hexaglide_hil.sea.sea_model_node:main',
            'sea_loop_analysis = hexaglide_hil.sea.loop_analysis:main',
            'recorder = hexaglide_hil.recording.recorder_node:main',
            'replay = hexaglide_hil.recording.replay:main',
            'report = hexaglide_hil.recording.report:main',
            'reindex = hexaglide_hil.recording.reindex:main',
            'hil_session = hexaglide_hil.bringup.hil_session:main',
            'robot_state = hexaglide_hil.control.robot_state:main',
            'bag_view = hexaglide_hil.recording.bag_view:main',
        ],
    },
)
