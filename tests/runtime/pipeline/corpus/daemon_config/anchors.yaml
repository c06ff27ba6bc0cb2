base_sensor: &s
  topic: /a
  frame_id: a
  translation: &t [0, 0, 0]
  rotation_xyzw: [0, 0, 0, 1]
sensors:
  - *s
  - {name: b, topic: /b, frame_id: b, translation: *t, rotation_xyzw: [0, 0, 0, 1]}
