# colcon builds this directory as the ROS 2 package mcaa_msgs, so rclpy and rclcpp nodes get the
# same types the Rust nodes put on the wire, messages and services. Cargo ignores this file (the
# test suite builds it with plain CMake into its rclpy venv: tests/cli/rclpy_msgs.rs).
cmake_minimum_required(VERSION 3.8)
project(mcaa_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AgentObservation.msg"
  "msg/AgentAction.msg"
  "msg/AgentState.msg"
  "msg/PoiState.msg"
  "msg/EnvState.msg"
  "msg/TrainingProgress.msg"
  "srv/StartEpisode.srv"
  "srv/StopEpisode.srv"
  "srv/LoadBundle.srv"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
