<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hrc_sim</name>
  <version>0.1.0</version>
  <description>The pybullet world (table, cans, UR5e, hand spheres) and the simulated human, as pure-Python cores and the world and human ROS 2 nodes.</description>
  <maintainer email="hrc@example.org">hrc developers</maintainer>
  <license>Apache-2.0</license>

  <depend>hrc_prm</depend>
  <depend>hrc_msgs</depend>
  <depend>hrc_common</depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- pybullet and imageio have no rosdep keys on every distro: pip (requirements.txt) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
