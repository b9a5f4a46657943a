"""ament_python package hexaglide_hil; executables land in lib/hexaglide_hil for `ros2 run`."""
import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'hexaglide_hil'
HERE = os.path.dirname(os.path.realpath(__file__))
REPO_CONFIG = os.path.join(HERE, '..', '..', 'config')


def _files(pattern):
    return sorted(glob.glob(os.path.join(HERE, pattern)))


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
    ('share/' + PACKAGE, ['package.xml']),
]
# The repository's config/ is the single source of truth; every package ships a copy in its share dir
# so an installed node finds it without the source tree.
for sub in ['', 'sea_states', 'raos', 'floaters', 'actuators']:
    files = sorted(glob.glob(os.path.join(REPO_CONFIG, sub, '*.yaml')) + glob.glob(os.path.join(REPO_CONFIG, sub, '*.csv')))
    if files:
        data_files.append((os.path.join('share', PACKAGE, 'config', sub), [os.path.relpath(f, HERE) for f in files]))
launch = [os.path.relpath(f, HERE) for f in _files(os.path.join('launch', '*.py'))]
if launch:
    data_files.append((os.path.join('share', PACKAGE, 'launch'), launch))
extra = [os.path.relpath(f, HERE) for f in _files(os.path.join(PACKAGE, 'data', '*'))]
if extra:
    data_files.append((os.path.join('share', PACKAGE, 'data'), extra))

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=data_files,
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
