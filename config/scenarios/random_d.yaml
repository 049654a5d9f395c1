name: random_d
description: ISO 8608 class D random road at 20 m/s, seed 1 (paper eq. 44, units corrected)
road:
  kind: iso8608
  class: D             # Gq(n0) = 1024e-6 m^3
  speed: 20.0          # v, m/s
  n0: 0.1              # reference spatial frequency, 1/m
  n00: 0.011           # cut-off spatial frequency, 1/m
  seed: 1
  sample_interval: 0.001   # s
  noise_convention: one_sided
duration: 10.0
score_window: [0.0, 10.0]
