<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hrc_prm</name>
  <version>0.1.0</version>
  <description>UR5e and scene model (kinematics, collision geometry, scenarios) and a cached joint-space probabilistic roadmap for hrc.</description>
  <maintainer email="hrc@example.com">hrc</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-networkx</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pybullet</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
