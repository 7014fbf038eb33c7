<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hrc_eval</name>
  <version>0.1.0</version>
  <description>Measuring hrc runs: the headless experiment runner (the live graph's loop without DDS), offline evaluation of bags (hrc_bag) and component replay.</description>
  <maintainer email="hrc@example.org">hrc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>hrc_prm</exec_depend>
  <exec_depend>hrc_sim</exec_depend>
  <exec_depend>hrc_belief</exec_depend>
  <exec_depend>hrc_planner</exec_depend>
  <exec_depend>hrc_msgs</exec_depend>
  <exec_depend>hrc_common</exec_depend>
  <exec_depend>hrc_bag</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- From PyPI (pinned in requirements.txt; no rosdep keys): mcap, mcap-ros2-support,
       rosbags, zstandard. -->
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
