<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mission_analysis</name>
  <version>0.1.0</version>
  <description>
    Computes the paper's figures (Figs. 3-8), the flight metrics and a report from a
    recorded bag or an offline runner's history.
  </description>
  <maintainer email="maintainers@users.noreply.smcwaypoint.example">Smcwaypoint maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>quad_common</exec_depend>
  <exec_depend>mcap_bag</exec_depend>
  <exec_depend>mission_runner</exec_depend>
  <exec_depend>smc_guidance</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- mcap and mcap-ros2-support have no rosdep key: requirements.txt pins them. -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- test_disturbance_stress.py drives the plant's wind models directly. -->
  <test_depend>quad_sim</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
