map:
  threads: two
