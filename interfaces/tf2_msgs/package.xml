<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <!-- A subset of ROS 2 Jazzy's tf2_msgs (geometry2, version 0.36.4): only TFMessage, its
       definition unchanged, so its type hash equals a real install's. -->
  <name>tf2_msgs</name>
  <version>0.36.4</version>
  <description>tf2_msgs/TFMessage of ROS 2 geometry2 (the message on /tf and /tf_static)</description>
  <maintainer email="clalancette@openrobotics.org">Chris Lalancette</maintainer>
  <license>BSD</license>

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
