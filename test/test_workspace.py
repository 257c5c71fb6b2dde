"""The workspace is what ARCHITECTURE.md fixes: four ament_python packages that colcon sees as ROS."""

import os
import subprocess
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ['roboturb_ik', 'roboturb_msgs_py', 'roboturb_planner', 'roboturb_sim']


@pytest.mark.parametrize('package', PACKAGES)
def test_package_xml_validates_as_format_3_ament_python(package):
    pkg = parse_package(str(ROOT / 'src' / package / 'package.xml'))  # raises on invalid
    assert pkg.package_format == 3
    assert pkg.get_build_type() == 'ament_python'
    assert '@' in pkg.maintainers[0].email
    assert (ROOT / 'src' / package / 'resource' / package).is_file()


def test_colcon_list_sees_ros_ament_python_packages():
    out = subprocess.run(['colcon', 'list', '--base-paths', 'src'], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout.split('\n')
    rows = sorted(line.split()[0:3:2] for line in out if line.strip())
    assert rows == [[p, '(ros.ament_python)'] for p in PACKAGES]


@pytest.mark.parametrize('package', PACKAGES)
def test_packages_are_installed_in_the_ament_index(package):
    prefixes = os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
    marker = [Path(p) / 'share/ament_index/resource_index/packages' / package for p in prefixes]
    assert any(m.is_file() for m in marker), f'{package} not in AMENT_PREFIX_PATH {prefixes}'
