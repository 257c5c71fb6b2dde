from glob import glob

from setuptools import find_packages, setup

package_name = 'roboturb_sim'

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
    description='Simulated hardware of the Roboturb.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': [
        'surface_measurement_node = roboturb_sim:run_surface_measurement_node',
        'joint_driver_node = roboturb_sim:run_joint_driver_node',
        'organize_scan = roboturb_sim:run_organize_scan',
    ]},
)
