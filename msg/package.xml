<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hypoid_msgs</name>
  <version>0.3.0</version>
  <description>Messages of the hypoid_dynamics node: dynamic mesh force, transmission error, sample blocks of the dynamic response of a hypoid gear pair, and the signals and levels of its virtual NVH sensors (SI units).</description>
  <maintainer email="hypoid-dynamics@example.invalid">hypoid_dynamics maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <!-- The packages whose types the .msg files in msg/ name (std_msgs/Header); their own
       dependencies (builtin_interfaces, through std_msgs) come with them. -->
  <depend>std_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
