name: sine
description: Sinusoidal road, 0.006 m amplitude at 1 Hz (paper eq. 43, case 2)
road:
  kind: sine
  amplitude: 0.006     # m
  frequency: 1.0       # Hz
duration: 10.0
score_window: [0.0, 10.0]
