<?xml version="1.0"?>
<package format="3">
  <name>coach_rig_ros</name>
  <version>0.1.0</version>
  <description>Full-vehicle virtual durability testing of a coach: flexible-body simulator, 10-channel spindle-coupled rig, RPC-style drive iteration and correlation analysis as a ROS 2 node graph.</description>
  <maintainer email="dev@coach-rig.invalid">coach_rig_ros developers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>coach_rig_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- not in rosdep: pip install numba rosbags asammdf threadpoolctl (see README) -->
  <test_depend>python3-pytest</test_depend>
  <export><build_type>ament_python</build_type></export>
</package>
