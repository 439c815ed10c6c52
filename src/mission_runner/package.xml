<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mission_runner</name>
  <version>0.1.0</version>
  <description>
    Composes the plant, waypoint, guidance and attitude cores into a mission: the offline
    runner, the Monte Carlo loop over wind seeds, and the nodes composed into one process
    (inner_loop, flight_stack).
  </description>
  <maintainer email="maintainers@users.noreply.smcwaypoint.example">Smcwaypoint maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>quad_common</exec_depend>
  <exec_depend>quad_sim</exec_depend>
  <exec_depend>smc_guidance</exec_depend>
  <exec_depend>waypoint_manager</exec_depend>
  <!-- monte_carlo finds config/paper_mission.yaml in this package's share directory. -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- flight_kernel.py; requirements.txt pins it. -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <!-- test_config_fuzz.py; requirements.txt pins it. -->
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
