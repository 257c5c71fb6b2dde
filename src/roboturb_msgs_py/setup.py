from setuptools import find_packages, setup

package_name = 'roboturb_msgs_py'

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Roboturb developers',
    maintainer_email='roboturb-dev@labsolda.ufsc.br',
    description='Roboturb message contract: names, QoS and numpy <-> message converters.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': []},
)
