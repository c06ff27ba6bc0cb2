sensors:
  - name: a
    topic: /a
    frame_id: a
    translation: [0, 0]
    rotation_xyzw: [0, 0, 0, 1]
