<?xml version="1.0"?>
<package format="3">
  <name>coach_rig_msgs</name>
  <version>0.1.0</version>
  <description>Interfaces of coach_rig_ros: channel blocks, iteration status, correlation report, iteration action.</description>
  <maintainer email="dev@coach-rig.invalid">coach_rig_ros developers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>action_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
