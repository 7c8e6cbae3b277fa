"""ament_python packaging of dexr_ros (also pip-installable: tools/setup.sh installs it editable)."""
import sys
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'dexr_ros'
ENTRY_POINTS = {
    'bringup': 'dexr_ros.bringup:main',
    'learner': 'dexr_ros.nodes.learner:main',
    'onpolicy_learner': 'dexr_ros.nodes.onpolicy_learner:main',
    'sim': 'dexr_ros.nodes.sim:main',
    'policy': 'dexr_ros.nodes.policy:main',
    'onpolicy_policy': 'dexr_ros.nodes.onpolicy_policy:main',
    'train': 'dexr_ros.train:main',
    'experiments': 'dexr_ros.experiments:main',
    'ctl': 'dexr_ros.ctl:main',
    'export': 'dexr_ros.export:main',
    'deploy': 'dexr_ros.deploy:main',
    'robot': 'dexr_ros.standin.robot:main',
    'report': 'dexr_ros.report:main',
    'render': 'dexr_ros.render:main',
    'lsvi_compare': 'dexr_ros.lsvi_compare:main',
}
# colcon (setup.py build / install / develop) installs the scripts into lib/dexr_ros, where
# `ros2 run dexr_ros <name>` finds them by their plain names. pip (a wheel, editable or not)
# puts them on PATH, where plain names like `train` or `sim` would shadow other tools: there
# they are dexr-<name>.
PIP_BUILD = any(cmd in sys.argv for cmd in ('bdist_wheel', 'editable_wheel', 'dist_info',
                                             'sdist'))
SCRIPTS = [f'{"dexr-" if PIP_BUILD else ""}{name} = {target}'
           for name, target in ENTRY_POINTS.items()]

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', sorted(glob('config/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='dexr_ros developers',
    maintainer_email='dev@dexr-ros.invalid',
    description='DEXR and its baselines on MuJoCo tasks as a graph of rclpy nodes.',
    license='Apache-2.0',
    entry_points={'console_scripts': SCRIPTS},
)
