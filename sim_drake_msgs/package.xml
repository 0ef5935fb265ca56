<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sim_drake_msgs</name>
  <version>0.1.0</version>
  <description>
    Messages of the Drake ROSbot simulation (sim_drake): a contact between two robots' body
    footprints as it starts (Collision) and the minimum clearance between any two robots over a
    report period (Separation).
  </description>
  <maintainer email="gp2.team@example.com">GP2 Team</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
