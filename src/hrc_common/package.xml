<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hrc_common</name>
  <version>0.1.0</version>
  <description>Pure-Python plumbing shared by every hrc node: one run_node() with clean SIGINT/SIGTERM stops and uniform exit codes, and the readiness handshake that starts an episode only when the graph is up.</description>
  <maintainer email="hrc@example.org">hrc developers</maintainer>
  <license>Apache-2.0</license>

  <depend>hrc_msgs</depend>

  <exec_depend>rclpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
