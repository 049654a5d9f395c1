name: bump
description: Single cosine bump, 0.03 m high, 2 m long, at 10 m/s (paper eq. 42, case 1)
road:
  kind: bump
  half_height: 0.015   # h, m (bump height 2h = 0.03 m)
  length: 2.0          # L, m
  speed: 10.0          # v, m/s: the bump lasts 0.2 s
duration: 3.0          # s
score_window: [0.0, 1.0]
