<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>quad_sim</name>
  <version>0.1.0</version>
  <description>
    Quadrotor plant simulation for the SMC waypoint-guidance project: rigid-body dynamics
    with first-order motor lag and a bounded random wind force, and an offline runner that
    composes the plant with the guidance, attitude and waypoint cores to fly the paper's
    mission without ROS.
  </description>
  <maintainer email="maintainers@users.noreply.smcwaypoint.example">Smcwaypoint maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>quad_common</exec_depend>
  <exec_depend>smc_guidance</exec_depend>
  <exec_depend>waypoint_manager</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- bag_format finds .msg definitions and type hashes through the ament index. -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- mcap (recorder, replay) and rosbags (tests) have no rosdep key: requirements.txt pins them. -->
  <exec_depend>python3-numpy</exec_depend>
  <!-- fast_plant.py; requirements.txt pins it. -->
  <exec_depend>python3-numba</exec_depend>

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
