<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fleet</name>
  <version>0.1.0</version>
  <description>
    Mission runner and dispatcher for fleets of GP2 robots: YAML missions validated with pydantic
    (JSON Schema export), per-robot goal lists or a task pool allocated to minimise total travel,
    one NavigateToGoal action client per robot (strictly sequential goals per robot, robots in
    parallel), failure policies, operator cancel services and CLI, a DiagnosticArray status topic,
    a live terminal view, atomic JSON reports with resume, path plots, and a one-command bring-up
    of the Drake simulation and the servers.
  </description>
  <maintainer email="gp2.team@example.com">GP2 Team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>unique_identifier_msgs</exec_depend>
  <exec_depend>group_gp2_interfaces</exec_depend>
  <exec_depend>fleet_interfaces</exec_depend>
  <exec_depend>group_gp2</exec_depend>
  <exec_depend>sim_drake</exec_depend>
  <exec_depend>sim_drake_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rich</exec_depend>
  <!-- the HTTP API of fleet serve (fleet/fleet/http/) -->
  <exec_depend>python3-fastapi</exec_depend>
  <exec_depend>python3-uvicorn</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- foxglove-sdk (the live view, fleet/ros/live.py) has no rosdep key: pip, pinned in requirements.txt -->
  <exec_depend>ament_index_python</exec_depend>
  <!-- fleet.ros.recorder / fleet.outputs.bag also need the pip packages mcap and mcap-ros2-support
       (pinned in requirements.txt; no rosdep key on Jazzy). -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
