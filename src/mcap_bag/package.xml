<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mcap_bag</name>
  <version>0.1.0</version>
  <description>
    Records and replays the mission topics as rosbag2 MCAP bags without rosbag2: the bag
    format, writer and reader, the recorder node, the replay node and a bag summary tool.
  </description>
  <maintainer email="maintainers@users.noreply.smcwaypoint.example">Smcwaypoint maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>quad_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- bag_format finds .msg definitions and type hashes through the ament index. -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- mcap (recorder, replay) and rosbags (tests) have no rosdep key: requirements.txt pins them. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- test_bag_fuzz.py; requirements.txt pins it. -->
  <test_depend>python3-hypothesis</test_depend>
  <!-- test_bag_format.py checks message definitions of types outside the contract too. -->
  <test_depend>sensor_msgs</test_depend>
  <test_depend>shape_msgs</test_depend>
  <test_depend>rmw_dds_common</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
