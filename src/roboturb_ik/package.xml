<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>roboturb_ik</name>
  <version>0.2.0</version>
  <description>Inverse kinematics of the Roboturb by the Davies method with virtual chains: screws, kinematic networks, closure-error control, trajectory and collision-avoidance chains (seed 001, chapters 3-7); IK node. The Roboturb model and URDF live in roboturb_description.</description>
  <maintainer email="roboturb-dev@labsolda.ufsc.br">Roboturb developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>roboturb_msgs_py</exec_depend>
  <exec_depend>roboturb_description</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
