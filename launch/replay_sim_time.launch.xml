<!-- Re-run a recording's commands through a fresh node in simulated time: ros2 bag play
     publishes the recorded speed and torque commands and /clock from the bag's time
     (1 kHz, the node's tick rate); the node (use_sim_time) advances its model to each
     /clock time, so the run is the recorded one whatever the machine's speed.
       ros2 launch hypoid_dynamics replay_sim_time.launch.xml bag:=/path/to/bag_dir
     The command topics must be those of the recording node (default /hypoid_dynamics/...);
     the bag's output topics are not played, so they do not collide with the new node's. -->
<launch>
  <arg name="bag" description="a bag directory recorded by the node (or any bag with its command topics)"/>
  <arg name="rate" default="1.0" description="playback rate"/>
  <arg name="commands" default="/hypoid_dynamics/cmd/input_speed /hypoid_dynamics/cmd/input_torque"
       description="the command topics to play"/>
  <arg name="params_file" default="$(find-pkg-share hypoid_dynamics)/config/hypoid_dynamics.yaml"
       description="the new node's settings"/>

  <node pkg="hypoid_dynamics" exec="hypoid_dynamics" name="hypoid_dynamics" output="screen">
    <param from="$(var params_file)"/>
    <param name="use_sim_time" value="true"/>
  </node>
  <executable cmd="ros2 bag play $(var bag) --clock 1000 --rate $(var rate) --topics $(var commands)"
              output="screen"/>
</launch>
