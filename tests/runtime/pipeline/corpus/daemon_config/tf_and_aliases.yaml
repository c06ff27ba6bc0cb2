frames: {odom: odom, base: base_link, base_aliases: [base, trunk]}
pose: {source: tf}
tf: {enabled: true, topic: /tf, static_topic: /tf_static, max_frames: 32, max_dynamic_links: 4,
     buffer_samples: 256}
sensors:
  - {name: front, topic: /lidar/front/points, frame_id: lidar_front}
  - name: back
    topic: /lidar/back/points
    frame_id: lidar_back
    translation: [-0.4, 0.0, 0.1]
    rotation_xyzw: [0.0, -0.7071067811865476, 0.0, 0.7071067811865476]
