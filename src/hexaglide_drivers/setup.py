"""ament_python package hexaglide_drivers; executables land in lib/hexaglide_drivers for `ros2 run`."""
import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'hexaglide_drivers'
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
