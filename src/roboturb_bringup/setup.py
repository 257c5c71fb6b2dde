from glob import glob

from setuptools import find_packages, setup

package_name = 'roboturb_bringup'

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/rviz', glob('rviz/*.rviz')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Roboturb developers',
    maintainer_email='roboturb-dev@labsolda.ufsc.br',
    description='The Roboturb cell as a whole: main job, report, launch file.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': [
        'main_job = roboturb_bringup:run_main_job',
        'record = roboturb_bringup:run_record',
        'foxglove_bridge = roboturb_bringup:run_foxglove_bridge',
        'studies = roboturb_bringup:run_studies',
    ]},
)
