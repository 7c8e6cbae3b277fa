"""ament_python packaging of dexr_ros (also pip-installable: tools/setup.sh installs it editable)."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'dexr_ros'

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
    entry_points={
        'console_scripts': [
            'bringup = dexr_ros.bringup:main',
            'learner = dexr_ros.nodes.learner:main',
            'sim = dexr_ros.nodes.sim:main',
            'policy = dexr_ros.nodes.policy:main',
            'train = dexr_ros.train:main',
            'experiments = dexr_ros.experiments:main',
        ],
    },
)
