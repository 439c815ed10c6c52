from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'quad_sim'
# The repository's top-level config/ (mission and parameter files), two levels above this
# file; colcon wants data_files relative to this directory.
here = os.path.dirname(os.path.abspath(__file__))
config_files = sorted(glob(os.path.join('..', '..', 'config', '*.yaml'), root_dir=here))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', config_files),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Smcwaypoint maintainers',
    maintainer_email='maintainers@users.noreply.smcwaypoint.example',
    description='Quadrotor plant simulation and offline mission runner',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'offline_runner = quad_sim.offline_runner:main',
            'quad_sim_node = quad_sim.quad_sim_node:main',
            'mcap_recorder = quad_sim.mcap_recorder:main',
            'bag_replay = quad_sim.bag_replay:main',
        ],
    },
)
