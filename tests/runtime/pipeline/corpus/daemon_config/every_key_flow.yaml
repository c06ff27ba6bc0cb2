frames: {odom: world, base: body}
pose: {source: tf, topic: /tf, buffer_samples: 77, wait_ms: 12.5}
sensors: [{name: top, topic: /top/points, frame_id: top_link, translation: [1.5, -2, 0.25], rotation_xyzw: [0, 0, 0.6, 0.8], max_points: 1234}]
assembly: {time_field: offset_time, merge_tolerance_ms: 7, sensor_timeout_ms: 99, min_range_m: 0.5}
map: {resolution_m: 0.05, memory_budget_mb: 12.5, max_range_m: 8, threads: 3, max_origin_spread_m: 1.5, prob_hit: 0.8, prob_miss: 0.3, clamp_min: 0.1, clamp_max: 0.95, occupancy_threshold: 0.6}
window: {cells: [80, 80, 40]}
model: {path: /m.vxw, max_input_voxels: 5000, keep_encoder_sets: true}
outputs: {risk_topic: /r, diagnostics_topic: /d, diagnostics_period_s: 2.5}
rings: {cloud: 5, pose: 6, scan: 7, window: 8}
dds: {domain: 42, transport: udp, profile_file: /p.xml}
