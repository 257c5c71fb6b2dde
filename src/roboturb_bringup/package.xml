<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>roboturb_bringup</name>
  <version>0.2.0</version>
  <description>The Roboturb cell as a whole: the main job (the node graph as processes, named stages, recorder, report and figures), the parameter files generated from the nodes' settings, and a launch file for a system ROS 2 install.</description>
  <maintainer email="roboturb-dev@labsolda.ufsc.br">Roboturb developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>roboturb_msgs_py</exec_depend>
  <exec_depend>roboturb_description</exec_depend>
  <exec_depend>roboturb_planner</exec_depend>
  <exec_depend>roboturb_ik</exec_depend>
  <exec_depend>roboturb_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- PyPI: mcap mcap-ros2-support (rosbag2-compatible MCAP), foxglove-sdk (the live bridge),
       coal (the report's independent link clearance): pinned in requirements.txt; no rosdep
       key -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-yaml</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
