from setuptools import find_packages, setup

package_name = 'mcap_bag'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Smcwaypoint maintainers',
    maintainer_email='maintainers@users.noreply.smcwaypoint.example',
    description='rosbag2 MCAP recording and replay of the mission topics',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'mcap_recorder = mcap_bag.mcap_recorder:main',
            'bag_replay = mcap_bag.bag_replay:main',
        ],
    },
)
