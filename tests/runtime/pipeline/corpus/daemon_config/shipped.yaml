# voxtrav daemon configuration. The defaults match voxtrav-lidar-sim (two RS-BPearl-like domes at
# 10 Hz, odometry odom -> base). Every key is optional (a missing key keeps the value below);
# unknown keys are errors. Check a file with `voxtrav --config FILE --check-config`.

frames:
  odom: odom          # world frame of the poses and of the published risk map
  base: base          # robot base frame

pose:
  source: odom        # odom: nav_msgs/Odometry on `topic`; tf: odom -> base in tf2_msgs/TFMessage
  topic: /odom
  buffer_samples: 1024
  wait_ms: 150        # how long a sweep waits for a pose at or after its newest point

# LiDARs merged into one sweep. T_base_sensor: translation (metres, base frame) and rotation as a
# unit quaternion [x, y, z, w] (base <- sensor). Values of sim_pipeline/src/lidar/lidar.cpp.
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

outputs:
  risk_topic: /voxtrav/risk
  diagnostics_topic: /diagnostics
  diagnostics_period_s: 1.0

rings:                     # pending items per stage before the oldest is dropped (and counted)
  cloud: 4
  pose: 16
  scan: 2
  window: 1

dds:
  domain: -1               # < 0: ROS_DOMAIN_ID, else 0
  transport: profile       # profile | shm | udp
  profile_file: ""         # empty: share/voxtrav/dds_profile.xml (see README, DDS boundary)
