from setuptools import find_packages, setup

package_name = 'quad_sim'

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
    description='Quadrotor plant simulation: dynamics, motor lag, wind and the plant node',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'quad_sim_node = quad_sim.quad_sim_node:main',
        ],
    },
)
