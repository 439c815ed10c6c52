from setuptools import find_packages, setup

package_name = 'smc_guidance'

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
    description='Discrete-time sliding-mode waypoint guidance and attitude PD control',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'smc_guidance_node = smc_guidance.smc_guidance_node:main',
            'attitude_pd_node = smc_guidance.attitude_pd_node:main',
        ],
    },
)
