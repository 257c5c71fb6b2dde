import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'roboturb_sim'
here = os.path.dirname(os.path.abspath(__file__))

# Executables (ros2 run roboturb_sim <name>) -> module with main(); each is installed to
# lib/roboturb_sim/ as soon as its module exists.
EXECUTABLES = [
    ('surface_measurement_node', 'surface_measurement_node'),
    ('joint_driver_node', 'joint_driver_node'),
    ('main_job', 'main_job'),
]
console_scripts = [f'{exe} = {package_name}.{module}:main' for exe, module in EXECUTABLES
                   if os.path.exists(os.path.join(here, package_name, module + '.py'))]

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.json')),
    ],
    package_data={package_name: ['data/*']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Roboturb developers',
    maintainer_email='roboturb-dev@labsolda.ufsc.br',
    description='Simulated hardware of the Roboturb.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': console_scripts},
)
