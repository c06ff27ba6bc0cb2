map:
  resolutoin_m: 0.1
