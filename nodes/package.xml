<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <!-- The Cargo package's name: cargo-ament-build installs under it (lib/nodes/mcaa-agent,
       share/nodes), colcon under this one, so the two must be the same. -->
  <name>nodes</name>
  <version>0.1.0</version>
  <description>The ROS 2 nodes of mcaa in Rust (ros2-client on RustDDS, no rcl): the simulator, agents (one slot or the team host) and the learner's progress. Installs mcaa-agent, the agent node a robot runs (ros2 run nodes mcaa-agent --slot rover_3 --ros-args -p bundle:=team.safetensors).</description>
  <maintainer email="mcaa@example.org">mcaa developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Built by cargo alone (colcon-ros-cargo runs cargo ament-build): no rclrs, rclpy or
       rosidl-generated code. The interfaces below are what the nodes speak on the wire, with
       their own CDR encoding (the msgs crate); a ROS user's tools need them to decode it. -->
  <exec_depend>mcaa_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
