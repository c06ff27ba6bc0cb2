# voxtrav daemon configuration. The defaults match voxtrav-lidar-sim (two RS-BPearl-like domes at
# 10 Hz, odometry odom -> base). Every key is optional (a missing key keeps the value below);
# unknown keys are errors. Check a file with `voxtrav --config FILE --check-config`. SIGHUP makes a
# running daemon re-read this file: fusion, islands, diagnostics_period_s and log.level apply at
# once; any other changed key is named in the log and needs a restart (docs/daemon.md, Reload).

# REP-105 roles: `odom` is the world frame voxtrav works and publishes in; `base` the robot base
# (a ROS robot's base_link); a `map` frame needs no name: clouds in it are placed through the TF
# tree like clouds in any other frame.
frames:
  odom: odom          # world frame of the poses and of the published risk map
  base: base          # robot base frame
  base_aliases: [base, base_link]  # other names of the base (an entry equal to `base` is skipped)

pose:
  source: odom        # odom: nav_msgs/Odometry on `topic`; tf: odom -> ... -> base from the TF tree
  topic: /odom        # (source odom only)
  buffer_samples: 1024
  wait_ms: 150        # how long a sweep waits for a pose at or after its newest point
  max_gap_ms: 250     # points between poses further apart are dropped (no interpolation)
  clock_jump_s: 1.0   # a pose older than the newest by more: clock jump, history cleared

tf:                        # /tf and /tf_static into a bounded transform buffer
  enabled: true
  topic: /tf               # best effort, volatile
  static_topic: /tf_static # reliable, transient local, keep last 100 (as tf2's static listener)
  max_frames: 64           # frames in the tree; transforms needing more are dropped and counted
  max_dynamic_links: 16    # /tf links with a history; more are dropped and counted
  buffer_samples: 1024     # history per /tf link (the oldest sample is evicted); links x
                           # samples at most 2^21 (128 MiB)
  link_horizon_s: 10.0     # a /tf link this far behind the newest /tf sample gives its slot to
                           # a new link when all are taken (counted: tf_reclaimed_links)

robot:
  urdf: ""                 # robot URDF: sensor extrinsics by link name and the self filter
  self_filter: true        # drop points inside the robot's collision bodies (needs urdf): the
                           # base-fixed links', and the moving links' posed from joint states
  self_filter_padding_m: 0.03
  joint_states_topic: /joint_states  # sensor_msgs/JointState, read only when the URDF has bodies
                           # on moving joints; "" : moving links not filtered
  joint_buffer_samples: 256  # history per joint (oldest evicted), 2..65536
  joint_max_gap_ms: 100    # no interpolation across wider joint-state gaps; a sweep waits (at
                           # most pose.wait_ms) for joint states only while they are this fresh
  joint_bucket_ms: 1.0     # moving-body poses computed once per this much point time (0.1..20)

# LiDARs merged into one sweep. T_base_sensor: translation (metres, base frame) and rotation as a
# unit quaternion [x, y, z, w] (base <- sensor). Values of sim_pipeline/src/lidar/lidar.cpp. Omit
# both to take T_base_sensor from the URDF link named frame_id (robot.urdf), else from /tf_static
# (the static chain base -> ... -> frame_id). frame_id is the sensor's frame (ray origins); clouds
# may arrive in any frame of the TF tree, odom included (then already deskewed by the driver).
sensors:
  - name: front
    topic: /lidar/front/points
    frame_id: lidar_front
    translation: [0.4, 0.0, 0.1]
    rotation_xyzw: [0.7071067811865476, 0.0, 0.7071067811865476, 0.0]
    max_points: 28800
  - name: back
    topic: /lidar/back/points
    frame_id: lidar_back
    translation: [-0.4, 0.0, 0.1]
    rotation_xyzw: [0.0, -0.7071067811865476, 0.0, 0.7071067811865476]
    max_points: 28800

assembly:
  time_field: auto         # auto | none | timestamp | t | time | offset_time
  merge_tolerance_ms: 50   # clouds whose stamps differ by less belong to one sweep
  sensor_timeout_ms: 150   # a sweep missing a sensor is integrated without it after this
  min_range_m: 0.2         # closer points are dropped (self hits)

map:
  resolution_m: 0.1        # must equal the model's arch.input.resolution_m
  memory_budget_mb: 40
  max_range_m: 10.0
  threads: 2               # integration threads, the map thread included
  max_origin_spread_m: 2.0

# The network window is fixed: 80 x 80 x 40 cells of map.resolution_m around the base, yaw-aligned.
window:
  cells: [80, 80, 40]

model:
  path: ""                 # voxtrav model file (.vxw); or pass --model FILE
  max_input_voxels: 40000
  keep_encoder_sets: false # only for random-weight models (tests, benchmarks): skip pruning

inference:
  threads: 0               # the network's threads, the inference thread included; the risk is the
                           # same for any count. 0: automatic, 1 on up to 4 CPUs, else half of
                           # them, at most 4 (docs/deploy-jetson.md: Xavier, Orin)

postprocess:              # applied in this order: fusion, then island removal
  fusion:                  # per-voxel risk filtered over time in the odom frame
    enabled: true
    time_constant_s: 0.5   # w <- min(w exp(-dt/tau), max - 1); r <- (w r + r_new) / (w + 1); w <- w + 1
    max_weight: 4.0        # the new frame weighs >= 1 / max_weight (1: no smoothing)
    max_age_s: 5.0         # entries older than this are forgotten
    capacity: 262144       # voxels remembered (power of two)
  islands:                 # traversable voxels not 26-connected to the robot's footprint -> risk 1
    enabled: true
    traversable_risk: 0.5  # traversable: lowest channel risk below this
    seed_radius_m: 0.6     # seeds: traversable voxels this close horizontally to the base
    seed_below_m: 1.2      # ... and at most this far below it

outputs:
  risk_topic: /voxtrav/risk          # sensor_msgs/PointCloud2 (RViz)
  native_risk_topic: /voxtrav/risk_map  # voxtrav_msgs/RiskMap (bounded, data sharing); "" = off
  diagnostics_topic: /diagnostics
  diagnostics_period_s: 1.0

services:                  # ROS 2 services (std_srvs/Trigger); call them with voxtrav-ctl or ros2
  enabled: true
  reset: /voxtrav/reset    # clear the occupancy map and the fused risk
  save_map: /voxtrav/save_map  # write the map (.bt) and the last risk map (.ply) to save_directory
  save_directory: /var/lib/voxtrav/maps  # created when missing; the reply names the files

log:
  level: info              # trace | debug | info | warn | error | critical | off (SIGHUP re-reads
                           # it; --log-level and SPDLOG_LEVEL take precedence)

rings:                     # pending items per stage before the oldest is dropped (and counted)
  cloud: 4
  pose: 16
  scan: 2
  window: 1

dds:
  domain: -1               # < 0: ROS_DOMAIN_ID, else 0
  transport: profile       # profile | shm | udp
  profile_file: ""         # empty: share/voxtrav/dds_profile.xml (see README, DDS boundary)
