<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hrc_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-compatible MCAP bags for hrc: the bag reader and writer (hrc_bag.bag), the record and play nodes.</description>
  <maintainer email="hrc@example.org">hrc developers</maintainer>
  <license>Apache-2.0</license>

  <depend>hrc_common</depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- From PyPI (pinned in requirements.txt; no rosdep keys): mcap, mcap-ros2-support,
       rosbags, zstandard. -->
  <exec_depend>python3-yaml</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
