"""The launch file for a system ROS 2 (no `launch` in the wheels): it parses, and names the
executables and parameter files the packages install, as the main job's launcher does."""

import ast
from pathlib import Path

import pytest

from roboturb_bringup.launcher import NODES

LAUNCH = Path(__file__).resolve().parents[1] / 'launch' / 'roboturb.launch.py'


def _graph():
    tree = ast.parse(LAUNCH.read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and node.targets[0].id == 'GRAPH':
            return ast.literal_eval(node.value)
    raise AssertionError('no GRAPH in the launch file')


def test_launch_file_starts_the_launcher_s_nodes():
    graph = _graph()
    assert {(p, e, n, c) for p, e, n, c in graph} == {(p, e, n, c) for n, (p, e, c) in
                                                      NODES.items()}
    tree = ast.parse(LAUNCH.read_text())
    assert any(isinstance(f, ast.FunctionDef) and f.name == 'generate_launch_description'
               for f in tree.body)


@pytest.mark.parametrize('package, executable, name, config', _graph())
def test_named_executables_and_config_files_are_installed(package, executable, name, config):
    from ament_index_python.packages import get_package_share_directory

    from roboturb_msgs_py.processes import find_executable
    assert Path(find_executable(package, executable)).is_file()
    path = Path(get_package_share_directory(package)) / 'config' / config
    assert path.is_file() and path.read_text().startswith(f'# {name} node')


def test_the_rviz_config_is_installed_and_shows_the_graph():
    import yaml
    from ament_index_python.packages import get_package_share_directory
    path = Path(get_package_share_directory('roboturb_bringup')) / 'rviz' / 'roboturb.rviz'
    config = yaml.safe_load(path.read_text())['Visualization Manager']
    assert config['Global Options']['Fixed Frame'] == 'roboturb_base'
    topics = {d['Class'].split('/')[-1]: [] for d in config['Displays']}
    for d in config['Displays']:
        value = d.get('Topic', d.get('Description Topic', {})).get('Value')
        topics[d['Class'].split('/')[-1]].append(value)
    assert topics['RobotModel'] == ['/robot_description'] and 'TF' in topics
    assert sorted(topics['PointCloud2']) == ['/roboturb/plan', '/roboturb/surface/grid']
    assert sorted(topics['MarkerArray']) == ['/roboturb/plan/markers', '/roboturb/scene/markers',
                                             '/roboturb/surface/markers']
    assert topics['Pose'] == ['/roboturb/tool_pose']
