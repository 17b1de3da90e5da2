<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <!-- A subset of Nav2's nav2_msgs (ROS 2 Jazzy, version 1.3.13): only the two planner
       actions, with their definitions unchanged, so their type hashes equal a real Nav2's. -->
  <name>nav2_msgs</name>
  <version>1.3.13</version>
  <description>The planner actions of Nav2's nav2_msgs (ComputePathToPose, ComputePathThroughPoses)</description>
  <maintainer email="stevenmacenski@gmail.com">Steve Macenski</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
