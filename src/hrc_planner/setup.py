from setuptools import find_packages, setup

package_name = 'hrc_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', ['config/planner.yaml', 'config/planner.spec.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hrc developers',
    maintainer_email='hrc@example.org',
    description='DESPOT online POMDP solver and hrc planner',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'planner = hrc_planner.planner_node:main',
        ],
    },
)
