name: sine
description: Sinusoidal road, 0.006 m amplitude at 1 Hz (paper eq. 43, case 2)
road:
  kind: sine
  amplitude: 0.006     # m
  frequency: 1.0       # Hz
speed: 10.0            # v, m/s: the bump's (the sine is in time); a half car's rear wheel
                       # meets the road wheelbase / v later, so a wavelength of 10 m
duration: 10.0
score_window: [0.0, 10.0]
