pose:
  source: tf
  topic: /tf
assembly:
  time_field: nanos
