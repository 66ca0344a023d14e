<!-- The hypoid_dynamics node with its settings (config/hypoid_dynamics.yaml) and,
     optionally, a gear-set params file.
       ros2 launch hypoid_dynamics hypoid_dynamics.launch.xml
       ros2 launch hypoid_dynamics hypoid_dynamics.launch.xml namespace:=/bench model:=nltv
       ros2 launch hypoid_dynamics hypoid_dynamics.launch.xml gear_params:=/path/axle_housing_sensors.yaml -->
<launch>
  <arg name="node_name" default="hypoid_dynamics" description="node name"/>
  <arg name="namespace" default="/" description="node namespace (absolute)"/>
  <arg name="params_file" default="$(find-pkg-share hypoid_dynamics)/config/hypoid_dynamics.yaml"
       description="the node's settings (ROS 2 params YAML)"/>
  <arg name="gear_params" default="$(find-pkg-share hypoid_dynamics)/config/hypoid_dynamics.yaml"
       description="a second params file over the first: a gear set, sensors (default: the settings again, which changes nothing)"/>
  <arg name="model" default="nlti" description="lti | nlti | nltv"/>
  <arg name="use_sim_time" default="false" description="follow /clock"/>
  <arg name="log_level" default="info" description="debug | info | warn | error | fatal"/>

  <node pkg="hypoid_dynamics" exec="hypoid_dynamics" name="$(var node_name)" namespace="$(var namespace)"
        output="screen" ros_args="--log-level $(var log_level)">
    <param from="$(var params_file)"/>
    <param from="$(var gear_params)"/>
    <param name="model" value="$(var model)"/>
    <param name="use_sim_time" value="$(var use_sim_time)"/>
  </node>
</launch>
