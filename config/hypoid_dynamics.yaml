# The node's settings for `ros2 launch hypoid_dynamics hypoid_dynamics.launch.xml`
# (installed to share/hypoid_dynamics/config/). ROS 2 params YAML; SI units.
#
# These are the built-in defaults of the node's own settings, shown so that they can be
# edited; the gear set (gear_set.*, mesh.*, bearings, damping, solver) is the built-in
# paper gear set (params/cheng_lim_2003.yaml in the source). To run another gear set or
# add virtual sensors, give its params file as well: launch arg `gear_params:=FILE`.
# Every parameter is listed in docs/node.md (Parameters).
/**:
  ros__parameters:
    publish_rate_hz: 1000.0          # Hz: ticks and the four scalar topics
    sample_rate_hz: 25600.0          # Hz: waveform samples
    waveform_block_size: 256         # samples per DynamicsWaveform message
    scalar_qos: reliable             # reliable | best_effort (the four 1 kHz scalar topics)
    publish_batch_period: 0.010      # s, 0..0.1: outputs leave in batches this often
    realtime_priority: 0             # 1..99: SCHED_FIFO tick loop (needs CAP_SYS_NICE); 0: normal
    model: nlti                      # lti | nlti | nltv
    initial_speed: 209.4395          # rad/s of the pinion until commanded (2000 rpm)
    initial_torque: 226.0            # N·m on the pinion until commanded (< 0: coast)
    limits:
      max_speed: 1000.0              # rad/s
      max_torque: 1000.0             # N·m
      max_acceleration: 1000.0       # rad/s²
    record:
      enabled: false                 # record every topic to a rosbag2 bag directory (MCAP)
      path: ""                       # "" = hypoid_dynamics_<UTC time> in the working directory
      compression: zstd              # zstd | lz4 | none
      compression_level: -3
      max_bytes: 1073741824          # bytes per file before a split (0: never)
      max_duration: 0.0              # s per file before a split (0: never)
