<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>devkit</name>
  <version>0.1.0</version>
  <description>
    Developer tooling of this repository, imported by its scripts, benchmarks and tests: the GP2
    mission harness on the Drake sim (processes, recorder, analysis), the submission builder and the
    shared test support (probes, scripted servers, launch-file loaders). Not part of the GP2
    submission and not needed by fleet or sim_drake at run time.
  </description>
  <maintainer email="gp2.team@example.com">GP2 Team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>group_gp2_interfaces</exec_depend>
  <exec_depend>group_gp2</exec_depend>
  <exec_depend>sim_drake</exec_depend>
  <exec_depend>fleet</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- Drake (pydrake, devkit.drake_gp2) has no rosdep key: `pip install drake` (as sim_drake). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
