"""ament_python package hexaglide_kinematics; executables land in lib/hexaglide_kinematics for `ros2 run`."""
import glob
import os

from setuptools import find_packages, setup

PACKAGE = 'hexaglide_kinematics'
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
