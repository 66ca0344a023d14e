# hypoid_dynamics — the gear set of Cheng & Lim (2003), Table 1, as ROS 2 parameters.
# SI throughout: m, kg, s, rad, N, N·m. This file is built into the binary as the default.
#
# Every value is tagged:
#   [T1]       Table 1 of the paper, converted to SI.
#   [inferred] Table 1 does not give it; the comment says how it was chosen.
#   [fitted]   inferred by fitting to Table 2 with `hypoid_dynamics calibrate`
#              (tests/calibration.rs checks that these numbers are what that command gives).
#   [TCA]      computed from Table 1's tooth surfaces by `hypoid_dynamics tca`
#              (tests/tca.rs checks that these numbers are what that command gives).
/**:
  ros__parameters:
    # ---- node (see README: Parameters) ----
    publish_rate_hz: 1000.0          # scalar topics, Hz
    sample_rate_hz: 25600.0          # waveform samples, Hz
    waveform_block_size: 256         # samples per DynamicsWaveform message (10 ms at 25.6 kHz)
    realtime_priority: 0             # 1..99: run the tick loop SCHED_FIFO at this priority (needs CAP_SYS_NICE); 0: normal
    scalar_qos: reliable             # reliable | best_effort for the 1 kHz scalar topics (waveform, diagnostics stay reliable)
    publish_batch_period: 0.010      # s, 0..0.1: the tick loop wakes this often, computes the ticks due and hands them over as one batch (0: every tick, lowest latency); 10 ms, the waveform's block period: about -55 % node CPU against 0 for up to +10 ms latency
    use_sim_time: false              # follow /clock (rosgraph_msgs/Clock) instead of the system clock; read at start-up
    model: nlti                      # nltv (time-varying mesh tables) | nlti (mean-point mesh, backlash) | lti (linear)
    initial_speed: 209.4395          # rad/s of the pinion (2000 rpm) until commanded
    initial_torque: 226.0            # N·m on the pinion until commanded (< 0: coast)
    limits:
      max_speed: 1000.0              # rad/s (9549 rpm)
      max_torque: 1000.0             # N·m; commands in [−max, max] (< 0: coast driving)
      max_acceleration: 1000.0       # rad/s²
    frames:                          # REP-105 frame ids and /tf_static (docs/node.md: Frames)
      prefix: ""                     # frames <prefix>/gear_set, /pinion_bearing, /gear_bearing, /mesh; "" = the node's full name without its leading /
      base: ""                       # parent frame of <prefix>/gear_set in /tf_static (e.g. base_link); "" = none, gear_set is the root
      base_xyz: [0.0, 0.0, 0.0]      # m: origin of the gear-set frame in the base frame
      base_rpy: [0.0, 0.0, 0.0]      # rad: roll, pitch, yaw of the gear-set frame in the base frame (fixed axes x, y, z)
    record:
      enabled: false                 # off: a node writes no files unless asked (about 5 GB an hour, zstd, when on)
      path: ""                       # bag directory; "" = hypoid_dynamics_<UTC time> in the working directory
      compression: zstd              # zstd | lz4 | none
      compression_level: -3          # zstd: -7..19 (negative: its fast levels; -3 as the MCAP C++ writer's "Fast"); lz4: 0..12 (0-2: fast mode)
      max_bytes: 1073741824          # split files at this size, bytes (1 GiB; 0: never)
      max_duration: 0.0              # split files after this long, s (0: never)
    # Virtual NVH sensors (README "Virtual sensors"): none by default. Each name in
    # `names` has its group `sensors.<name>.*`; params/axle_housing_sensors.yaml adds
    # two accelerometers and a microphone on an axle housing (--params-file it).
    sensors:
      names: []
    solver:
      rtol: 1.0e-6                   # relative tolerance of the adaptive DP5(4) pair
      atol: 1.0e-11                  # absolute tolerance, m (rad for shaft twist)
      max_step: 1.0e-4               # s; bounds the step (guards are checked at its middle and end) so no contact switch is stepped over
      fixed_step: 0.0                # s; > 0 selects the fixed-step (hard real-time) mode

    gear_set:
      pinion_teeth: 10               # [T1]
      gear_teeth: 43                 # [T1]
      gear_face_width: 0.048         # m [T1]
      gear_face_angle: 1.2834        # rad [T1]
      gear_root_angle: 1.2322        # rad [T1]
      gear_addendum: 0.00341         # m [T1]
      gear_dedendum: 0.01042         # m [T1]
      mean_cone_distance: 0.15214    # m [T1]
      pinion_offset: 0.03175         # m [T1]
      # [TCA] from the tooth surfaces at the blank's mean point (mean section, pitch
      # height: the point geometry.rs models, the pitch point of the pitch cones):
      # `hypoid_dynamics tca --json -p tca.pinion_variant:=tilted_formate`, whose mean
      # point is there, gives spiral_angle_deg 46.3135 and pressure_angle_deg 20.0213 (drive
      # flank). That output depends weakly on this value (via the blank-based pinion pitch
      # cone, 1.3e-5 rad/rad): 0.8083237 is its fixed point. Before issue 13 these were
      # [inferred]: 50° (a typical automotive value) and 21.25° (mean of the blade angles).
      pinion_spiral_angle: 0.8083237 # rad (46.3135°) [TCA]
      pressure_angle: 0.3494377      # rad (20.0213°) [TCA]

    # ---- tooth surfaces and unloaded tooth contact analysis (`hypoid_dynamics tca`) ----
    # Table 1's machine settings in SI (the table prints radians and mm). The sign and
    # reference conventions of Table 1 are not printed; the ones assumed are in
    # src/physics/tca/machine.rs ([inferred]).
    tca:
      # [inferred] conjugate | tilted_formate | machine | synthesized: how the pinion is
      # generated (src/physics/tca/mod.rs). synthesized (default): Table 1's pinion
      # settings with the tilt, swivel, ratio of roll, sliding base and machine centre to
      # back derived by local synthesis for the targets below (synthesis.rs); machine:
      # Table 1's pinion settings on a cradle, with the tilt and sign reading below; tilted_formate: Table 1's pinion cutter on a
      # generating gear that imitates the formate gear, touching it at the mean point;
      # conjugate: generated by the gear flank itself (no mismatch).
      pinion_variant: synthesized
      # Design targets of the `synthesized` pinion at the gear's mean point (local
      # synthesis, src/physics/tca/synthesis.rs), all [inferred] design choices:
      synthesis:
        # rad (8 arcsec): predesigned parabolic TE over a cycle, a level Litvin's examples
        # use (from memory): it absorbs a few arcsec of linear TE from misalignment
        # while each pair's parabola stays shallow.
        te_amplitude: 3.8785e-5
        # rad (+20°): path on the projected gear tooth from the root line, toe → heel: the
        # flank's diagonal is 15.8° (toe at the pinion tip line to heel at the face); 20° is
        # the nearest that keeps one pitch's path inside the blank (15°: 50.7 mm, reaches
        # toe and heel). The other diagonal is not usable from Table 1 (−20°, −30°: no
        # convergence; −10°: 194 arcsec and edge contact over the cycle).
        path_angle: 0.3490659
        # m: major axis 2a of the contact ellipse at the mean point for elastic_approach,
        # about a fifth of the 48 mm face width (a choice).
        ellipse_major: 0.010
        # m: height of the mean contact point M (the bearing centre) above the gear root
        # at the mean section: the middle of the working depth, between the pinion tip
        # line (clearance 1.54 mm) and the gear top (13.83 mm). The pitch height (the
        # dedendum, 10.42 mm) puts M 3.4 mm below the gear top and the 10 mm ellipses
        # over it.
        mean_height: 0.007685
        # rad (−40°): the coast side's path at its mean point (gear concave flank): the
        # side of the diagonal the coast synthesis reaches from the drive side's settings
        # (−20° did not converge; +20° neither). Table 1 gives no coast settings at all.
        coast_path_angle: -0.6981317
      flank: drive                   # drive (gear convex, pinion concave) | coast
      elastic_approach: 6.35e-6      # m [inferred] the usual 0.00025 in of unloaded TCA
      roll_positions: 200            # roll positions per mesh cycle
      mesh_cycles: 2
      # [inferred] clearance at the pinion tip: 1/8 of the working depth of Table 1's
      # gear depth (addendum + dedendum = working depth + clearance).
      clearance: 0.00154             # m
      gear:
        machine_root_angle: 1.2287   # rad [T1]
        machine_center_to_back: 0.00127  # m [T1]
        horizontal: 0.085598         # m [T1]
        vertical: 0.096177           # m [T1]
        blade_angle: 0.3927          # rad [T1]
        nominal_radius: 0.1143       # m [T1]
        point_width: 0.00381         # m [T1]
      pinion:
        blade_angle: 0.3491          # rad [T1]
        point_radius: 0.10845        # m [T1] (the concave, drive side: outside blade)
        radial: 0.118513             # m [T1]
        cradle_angle: 1.0614         # rad [T1]
        swivel: -0.7046              # rad [T1] (no effect without a tilt; Table 1 gives none)
        sliding_base: 0.018242       # m [T1]
        blank_offset: 0.024542       # m [T1]
        machine_root_angle: -0.0226  # rad [T1]
        machine_center_to_back: -0.0045847  # m [T1]
        ratio_of_roll: 3.9936        # [T1] ω_work/ω_cradle
        # [inferred] coast (convex) side cutter: Table 1 gives one side only; the same
        # lengthwise mismatch as the drive side, mirrored: gear concave radius + 3.945 mm.
        coast_point_radius: 0.12015  # m
        # [inferred] for the `machine` pinion. Table 1 gives a swivel but no tilt, and as
        # printed its settings generate no pinion that meshes with the gear (under any of
        # 64 sign readings, untilted). Fitted: the tilt and sign reading with which the
        # generated pinion touches the gear's mean point in mesh with the same normal
        # (src/physics/tca/mod.rs, PinionSettings::in_fitted_convention; residual 0.018).
        tilt: 0.23864                # rad (13.67°): the cutter axis turned about the
        tilt_axis_offset: 1.5707963  # rad: cradle-plane line at angle q + j + this offset
        fitted_convention: true      # false: the settings' signs literally as printed

    system:
      pinion_inertia: 8.3e-3         # kg·m² [T1]
      pinion_mass: 12.0              # kg [T1]
      driver_inertia: 5.5e-3         # kg·m² [T1]
      load_inertia: 0.10             # kg·m² [T1]
      gear_mass: 49.5                # kg [T1]
      gear_inertia: 0.52             # kg·m² [T1]
      pinion_bending_stiffness: 1.0e6    # N·m/rad [T1]
      pinion_torsional_stiffness: 1.0e4  # N·m/rad [T1]
      gear_bending_stiffness: 8.0e6      # N·m/rad [T1]
      gear_torsional_stiffness: 5.0e5    # N·m/rad [T1]
      axial_support_stiffness: 1.0e8     # N/m [T1]
      lateral_support_stiffness: 3.0e8   # N/m [T1]
      # [fitted] Bending enters the lateral stiffness as kb/L² (no tilt coordinates in the
      # §4.1 model). L fitted so the pure-translation modes equal Table 2's 887.9 Hz (x1)
      # and 427.4 Hz (gear); with 3e8 N/m alone they would be 795.8 and 391.8 Hz.
      pinion_bending_lever: 0.116657     # m [fitted]
      gear_bending_lever: 0.374727       # m [fitted]

    damping:
      # [inferred] mesh damping ratio: the low end of the literature's 0.02–0.10. With it
      # 113 N·m separates near the top mode with a jump and hysteresis (the paper: jump
      # near 1250 Hz) while 509 and 790 N·m stay in contact, as in the paper; 0.035 gave
      # separation but no measurable hysteresis.
      mesh: 0.02
      support: 0.02   # [inferred] bearing damping ratio; the paper: 0.01–0.02
      shaft: 0.02     # [inferred] shaft torsion damping ratio; the paper: 0.01–0.02

    mesh:
      backlash: 1.0e-4      # m along the line of action [inferred] (0.1 mm, usual axle value)
      friction: 0.0         # μ; the paper's results use 0
      # Time-varying mesh (model nltv). A mesh table file (CSV, format in the README and
      # `hypoid_dynamics mesh-tables --help`) from your own loaded tooth contact analysis,
      # or "" for the default tables built from the blank data and `contact` below
      # (`hypoid_dynamics mesh-tables --out F` writes them).
      tables: ""
      contact:
        nodes: 64                      # roll-angle nodes per mesh cycle
        cutter_radius: 0.1143          # m [T1] gear cutter nominal radius: the tooth trace's arc
        # [inferred] lengthwise travel of a pair's contact point per mesh cycle: 1/4 of the
        # face width, so a pair's path covers 35–45 % of the face (a localized bearing).
        lengthwise_travel: 0.012       # m
        # [inferred] loaded contact ratio εL = light + (heavy − light)·T/(T + torque):
        # 1.35 at 113 N·m … 1.71 at 790 N·m, so 1 or 2 pairs share the load (Fig. 7) and
        # a single pair carries it longer at light load (larger variation, Fig. 6).
        contact_ratio_light: 1.1
        contact_ratio_heavy: 1.9
        contact_ratio_torque: 250.0    # N·m
        # [inferred] coast flank pressure angle: Table 1's pinion blade angle (the drive
        # flank uses gear_set.pressure_angle, [TCA] 20.02°); hypoid flanks are asymmetric.
        coast_pressure_angle: 0.3491   # rad (20°)
        # [inferred] coast-flank stiffness over drive km (smaller pressure angle, shorter
        # contact): used only in back-side contact.
        coast_stiffness_ratio: 0.9
      # Per torque level: km [fitted to Table 2's top mode at 113/226/509 N·m; 790 N·m
      # inferred from Fig. 5's plateau above 500 N·m], LTE Fourier coefficients of §2
      # along the line of action, m [inferred: fundamental falling with load and the
      # second harmonic gaining weight as in Fig. 4; amplitudes of a few tenths of a µm].
      levels:
        t113:
          torque: 113.0
          stiffness: 3.4325e8
          lte_mean: 0.0
          lte_cos: [1.8e-6, 0.30e-6, 0.12e-6]
          lte_sin: [0.5e-6, 0.10e-6, 0.05e-6]
        t226:
          torque: 226.0
          stiffness: 4.9657e8
          lte_mean: 0.0
          lte_cos: [1.2e-6, 0.30e-6, 0.12e-6]
          lte_sin: [0.3e-6, 0.10e-6, 0.05e-6]
        t509:
          torque: 509.0
          stiffness: 5.5936e8
          lte_mean: 0.0
          lte_cos: [0.5e-6, 0.28e-6, 0.12e-6]
          lte_sin: [0.1e-6, 0.10e-6, 0.05e-6]
        t790:
          torque: 790.0
          # [inferred] the plateau: 1.3 % above 509 N·m (6.0e8 before the [TCA] angles)
          stiffness: 5.67e8
          lte_mean: 0.0
          lte_cos: [0.4e-6, 0.28e-6, 0.12e-6]
          lte_sin: [0.1e-6, 0.10e-6, 0.05e-6]
