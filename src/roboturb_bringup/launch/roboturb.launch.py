"""Start the Roboturb graph on a system ROS 2 Jazzy.

    ros2 launch roboturb_bringup roboturb.launch.py [namespace:=/cell_2] [time_scale:=5.0]
        [scene_file:=/path/scene.yaml | scene_file:=none]

The same four nodes as the main job, each with its installed parameter file. The arm does not
move until told to: call `ros2 service call /ik/execute std_srvs/srv/Trigger` after a solve.
Arguments: `namespace` (default none) moves the whole graph, `time_scale` the driver's speed,
`scene_file` the cell's walls, one value for the three nodes that use them (the markers shown,
the IK's obstacles, the driver's guard): '' (default) the installed default scene, `none` no
obstacles; `rviz:=true` starts RViz with `share/roboturb_bringup/rviz/roboturb.rviz`. Where
robot_state_publisher is installed it publishes /tf from /joint_states and the installed URDF
(the wheels have none: the bridge and the recorder compute /tf themselves).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# (package, executable, node name, parameter file): as roboturb_bringup.launcher.NODES
# (a test keeps them equal)
GRAPH = (
    ('roboturb_sim', 'surface_measurement_node', 'surface_measurement',
     'surface_measurement.yaml'),
    ('roboturb_planner', 'planner_node', 'planner', 'planner.yaml'),
    ('roboturb_ik', 'ik_node', 'ik', 'ik.yaml'),
    ('roboturb_sim', 'joint_driver_node', 'joint_driver', 'joint_driver.yaml'),
)

SCENE_USERS = ('surface_measurement', 'ik', 'joint_driver')


def _installed(package: str) -> bool:
    try:
        get_package_share_directory(package)
    except LookupError:          # PackageNotFoundError
        return False
    return True


def generate_launch_description() -> LaunchDescription:
    namespace = LaunchConfiguration('namespace')
    actions = [DeclareLaunchArgument('namespace', default_value=''),
               DeclareLaunchArgument('time_scale', default_value='1.0'),
               DeclareLaunchArgument('scene_file', default_value=''),
               DeclareLaunchArgument('rviz', default_value='false')]
    for package, executable, name, config in GRAPH:
        params = [os.path.join(get_package_share_directory(package), 'config', config)]
        if name == 'joint_driver':
            params.append({'time_scale': LaunchConfiguration('time_scale')})
        if name in SCENE_USERS:
            params.append({'scene_file': LaunchConfiguration('scene_file')})
        actions.append(Node(package=package, executable=executable, name=name,
                            namespace=namespace, parameters=params, output='screen'))
    share = get_package_share_directory('roboturb_bringup')
    if _installed('robot_state_publisher'):
        urdf = os.path.join(get_package_share_directory('roboturb_description'), 'urdf',
                            'roboturb.urdf')
        with open(urdf) as f:
            description = f.read()
        actions.append(Node(package='robot_state_publisher', executable='robot_state_publisher',
                            namespace=namespace, output='screen',
                            parameters=[{'robot_description': description}]))
    if _installed('rviz2'):
        actions.append(Node(package='rviz2', executable='rviz2', output='screen',
                            arguments=['-d', os.path.join(share, 'rviz', 'roboturb.rviz')],
                            condition=IfCondition(LaunchConfiguration('rviz'))))
    return LaunchDescription(actions)
