<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>roboturb_description</name>
  <version>0.2.0</version>
  <description>The Roboturb and its cell as data: kinematic model, limits, encoders, inertias, the default scene (channel walls, monitored points), the URDF generated from that data, and the rotation primitives every package shares.</description>
  <maintainer email="roboturb-dev@labsolda.ufsc.br">Roboturb developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>roboturb_msgs_py</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-trimesh</exec_depend>

  <!-- PyPI: coal (the independent clearance check), numpy-stl (the tests' STL writer):
       pinned in requirements.txt -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-scipy</test_depend>
  <test_depend>std_msgs</test_depend>
  <test_depend>visualization_msgs</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
