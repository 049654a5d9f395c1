# Sensors of a production car (see README, "Real sensors ..."). Every field is optional and
# 0 switches its stage off. Accelerometers in data-sheet units: noise_density ug/sqrt(Hz)
# (one-sided), bias and resolution mg, range g (+/-), bandwidth Hz (first-order -3 dB),
# delay samples of the plant step. Deflection in m and m/sqrt(Hz).
seed: 20260101              # noise generators' seed (any; fixed for reproducible runs)

# Body accelerometer: Murata SCA3300-D01, 3-axis capacitive 3D-MEMS accelerometer, data
# sheet Doc.No. 3165 Rev. 2, measurement mode 1 (+/-3 g with the 70 Hz low-pass).
body_acceleration:
  noise_density: 37.0       # ug/sqrt(Hz), data sheet ("ultra-low 37 ug/sqrt(Hz) noise density")
  bandwidth: 70.0           # Hz, data sheet (mode 1 low-pass filter; modelled first order)
  range: 3.0                # g, data sheet (mode 1: +/-3 g)
  resolution: 0.37037       # mg per LSB = 1 / 2700 LSB/g (mode 1 sensitivity, data sheet)
  bias: 1.0                 # mg, assumed: residual offset after zero calibration at rest
  delay: 1                  # samples: the SPI off-frame protocol answers a read in the next
                            # frame (data sheet), one frame per plant step

# Suspension deflection: a ride-height (potentiometric or Hall) sensor read by a 12-bit ADC
# over +/-0.1 m. Assumed figures (no data sheet): one LSB of resolution, noise of the same
# order, no filtering, no delay.
deflection:
  noise_density: 2.0e-6     # m/sqrt(Hz), assumed (4.5e-5 m rms over 500 Hz: about one LSB)
  range: 0.1                # m, assumed
  resolution: 4.8828e-5     # m per LSB = 0.2 m / 4096, assumed 12-bit ADC

# Wheel accelerometer: not fitted (no controller reads it); the channel passes the plant's.
wheel_acceleration: {}
