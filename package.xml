<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hypoid_dynamics</name>
  <version>0.3.0</version>
  <description>Real-time nonlinear time-varying dynamics of a hypoid gear pair (Cheng and Lim, 2003) as a ROS 2 node publishing dynamic mesh force, bearing forces, transmission error and virtual NVH sensor signals (SI units), with offline NVH analyses on the same executable.</description>
  <maintainer email="hypoid-dynamics@example.invalid">hypoid_dynamics maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Built by colcon-ros-cargo (cargo-ament-build): the Cargo package of the same name,
       whose binary `hypoid_dynamics` is installed as lib/hypoid_dynamics/hypoid_dynamics. -->

  <!-- The message package of the node's topics: built first in the same workspace, so
       that ros2 topic echo, rosbag2 and rclpy/rclcpp subscribers can read them. The node
       itself carries its own copy of the types. -->
  <exec_depend>hypoid_msgs</exec_depend>
  <!-- launch/: ros2 launch with XML launch files (launch_xml), the node (launch_ros),
       and ros2 bag play with its MCAP storage for the sim-time replay. -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_xml</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ros2bag</exec_depend>
  <exec_depend>rosbag2_storage_mcap</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
