from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'mission_runner'
# The repository's top-level config/ (mission and parameter files), two levels above this
# file; colcon wants data_files relative to this directory.
here = os.path.dirname(os.path.abspath(__file__))
config_files = sorted(glob(os.path.join('..', '..', 'config', '*.yaml'), root_dir=here))
study_files = sorted(glob(os.path.join('..', '..', 'config', 'studies', '*.yaml'),
                          root_dir=here))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', config_files),
        ('share/' + package_name + '/config/studies', study_files),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Smcwaypoint maintainers',
    maintainer_email='maintainers@users.noreply.smcwaypoint.example',
    description=('The mission composed: closed loop, offline runner, Monte Carlo, study '
                 'runner; inner_loop, flight_stack'),
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'offline_runner = mission_runner.offline_runner:main',
            'monte_carlo = mission_runner.monte_carlo:main',
            'study = mission_runner.study:main',
            'inner_loop = mission_runner.inner_loop:main',
            'flight_stack = mission_runner.flight_stack:main',
        ],
    },
)
