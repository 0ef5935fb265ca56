<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fleet_interfaces</name>
  <version>0.1.0</version>
  <description>
    Interfaces of the fleet dispatcher: the DispatchTask action (a task of several stops with a
    robot, priority, earliest start and deadline; feedback with state, stop index, predicted
    finish and deadline risk; a result per stop) and its Stop message.
  </description>
  <maintainer email="gp2.team@example.com">GP2 Team</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>geometry_msgs</depend>
  <!-- rosidl_generate_interfaces requires it for .action files (it finds it itself). -->
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
