# The ament interface package hypoid_msgs: copy or symlink this folder (msg/ of the
# hypoid_dynamics repository) into <workspace>/src and `colcon build --packages-select
# hypoid_msgs`. Only the files listed below belong to the package; deps/ holds copies of
# standard ROS 2 definitions for hypoid_dynamics' own build.rs and is not built here.
cmake_minimum_required(VERSION 3.8)
project(hypoid_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/DynamicsWaveform.msg"
  "msg/MeshForce.msg"
  "msg/SensorLevels.msg"
  "msg/SensorWaveform.msg"
  "msg/TransmissionError.msg"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
