cmake_minimum_required(VERSION 3.20)
project(coach_rig_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)
# The PyPI ROS wheels were built in manylinux: their exported <pkg>__rosidl_generator_py targets
# carry /opt/python/cp311-cp311/... include dirs. Point them at this interpreter instead (no-op in
# a normal ROS 2 install, where the paths exist).
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
foreach(_dep builtin_interfaces std_msgs action_msgs unique_identifier_msgs service_msgs)
  if(TARGET ${_dep}::${_dep}__rosidl_generator_py)
    get_target_property(_inc ${_dep}::${_dep}__rosidl_generator_py INTERFACE_INCLUDE_DIRECTORIES)
    if(_inc MATCHES "/opt/python/")
      set_target_properties(${_dep}::${_dep}__rosidl_generator_py PROPERTIES
        INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endif()
endforeach()
# Installed libraries find their siblings without LD_LIBRARY_PATH (RUNPATH): lib/*.so next to each
# other ($ORIGIN), the Python extension modules in lib/python3.X/site-packages/coach_rig_msgs/
# three levels below lib ($ORIGIN/../../..). Another ROS environment's bootstrap sets
# LD_LIBRARY_PATH to its own lib only; `ros2 topic echo` from there then still loads these.
set(CMAKE_INSTALL_RPATH "$ORIGIN;$ORIGIN/../../..")
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ChannelBlock.msg"
  "msg/IterationStatus.msg"
  "msg/CorrelationReport.msg"
  "msg/BlockAck.msg"
  "srv/Command.srv"
  "action/RunIteration.action"
  DEPENDENCIES builtin_interfaces std_msgs action_msgs)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
