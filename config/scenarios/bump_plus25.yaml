name: bump_plus25
description: The bump of case 1 with its height raised by 25 % (paper section 4.4)
road:
  kind: bump
  half_height: 0.015
  length: 2.0
  speed: 10.0
  scale: 1.25          # h x 1.25
duration: 3.0
score_window: [0.0, 1.0]
