"""The workspace is what ARCHITECTURE.md fixes: six ament_python packages colcon sees as ROS."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ['roboturb_bringup', 'roboturb_description', 'roboturb_ik', 'roboturb_msgs_py',
            'roboturb_planner', 'roboturb_sim']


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


def test_simulated_hardware_imports_neither_planner_nor_ik():
    sim = ROOT / 'src' / 'roboturb_sim'
    found = [f'{f.relative_to(ROOT)}:{k + 1}' for f in sim.rglob('*.py')
             for k, line in enumerate(f.read_text().splitlines())
             if 'roboturb_planner' in line or 'roboturb_ik' in line]
    assert not found, found


def test_lower_packages_never_import_higher_ones():
    order = ['roboturb_msgs_py', 'roboturb_description', 'roboturb_planner', 'roboturb_ik',
             'roboturb_sim', 'roboturb_bringup']
    level = {p: k for k, p in enumerate(order)}
    level['roboturb_planner'] = level['roboturb_ik'] = level['roboturb_sim'] = 2
    bad = []
    for pkg in order:
        for f in (ROOT / 'src' / pkg / pkg).rglob('*.py'):
            for line in f.read_text().splitlines():
                words = line.replace(',', ' ').split()
                if words[:1] in (['from'], ['import']) and len(words) > 1:
                    other = words[1].split('.')[0]
                    if other in level and other != pkg and level[other] >= level[pkg]:
                        bad.append(f'{f.relative_to(ROOT)}: {line.strip()}')
    assert not bad, bad


def test_parameter_files_are_generated_from_the_settings():
    r = subprocess.run([sys.executable, '-m', 'roboturb_bringup.config_files', '--check'],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
