<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>smc_guidance</name>
  <version>0.1.0</version>
  <description>
    Implements the paper's discrete-time quasi-sliding-mode waypoint guidance (eqs. 5-23),
    its thrust and attitude setpoints (Section 3.5), the saturated attitude PD inner loop
    (Section 4.1) and a cascaded PID baseline, as numpy cores and two nodes.
  </description>
  <maintainer email="maintainers@users.noreply.smcwaypoint.example">Smcwaypoint maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>quad_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- compiled_pd.py; requirements.txt pins it. -->
  <exec_depend>python3-numba</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
