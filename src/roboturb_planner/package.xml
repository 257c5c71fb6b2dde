<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>roboturb_planner</name>
  <version>0.2.0</version>
  <description>Weld path planning for the Roboturb: bicubic Bezier surface network from the measured grid, reference surface, erosion boundary by surface-surface intersection, scallop-height parallel paths in interleaved layers (seed 001, chapter 2); planner node.</description>
  <maintainer email="roboturb-dev@labsolda.ufsc.br">Roboturb developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>roboturb_msgs_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>roboturb_sim</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
