<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>group_gp2_interfaces</name>
  <version>0.1.0</version>
  <description>
    NavigateToGoal action interface for the GP2 navigation stack: a goal position and final
    heading in the odom frame, feedback with the current pose and distance remaining, and a
    result with success, total distance travelled and elapsed time.
  </description>
  <maintainer email="gp2.member1@umd.edu">GP2 Member One</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
