from glob import glob

from setuptools import find_packages, setup

package_name = 'roboturb_planner'

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Roboturb developers',
    maintainer_email='roboturb-dev@labsolda.ufsc.br',
    description='Weld path planning for the Roboturb.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': [
        'planner_node = roboturb_planner:run_planner_node',
    ]},
)
