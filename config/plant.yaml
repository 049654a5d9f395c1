# Nonlinear quarter car, paper eqs. 1-6 and Table 1; values the paper leaves out are pinned
# by the benchmark specification (marked "assumed"). SI units throughout.
sprung_mass: 94.38            # m_c nominal, kg (Table 1)
sprung_mass_min: 94.38        # m_c lower bound for the uncertainty study, kg (assumed)
sprung_mass_max: 154.3        # m_c upper bound, kg (assumed)
unsprung_mass: 23.92          # m_w, kg (Table 1)
spring_linear: 8400.0         # k_s, N/m (Table 1, c_c)
spring_cubic: 1.0e6           # k_ns, N/m^3 (assumed)
damping_extension: 800.0      # C_s1 for x_c' - x_w' > 0, N s/m (assumed)
damping_compression: 600.0    # C_s2 for x_c' - x_w' <= 0, N s/m (assumed)
tire_stiffness: 152186.0      # k_t, N/m (Table 1, c_w)
tire_damping: 50.0            # C_t, N s/m (Table 1, d_w)
friction_suspension:          # F_f1 tanh(k_f1 (x_c' - x_w')), inside the suspension
  enabled: true
  force: 115.0                # F_f1, N (Table 1)
  scaling: 125.0              # k_f1, s/m (Table 1)
friction_body:                # F_f2 tanh(k_f2 x_c'), chassis guides against the body
  enabled: true
  force: 20.0                 # F_f2, N (Table 1)
  scaling: 125.0              # k_f2, s/m (Table 1)
actuator_force_limit: 2000.0  # |F| saturation, N (assumed)
travel_limit: 0.05            # allowed suspension travel, m (assumed)
gravity: 9.81                 # m/s^2
step: 0.001                   # fixed integration step, s (1 kHz)
substeps: 1                   # RK4 sub-steps per step (1: error < 4e-7 m on the bump, see README)

# Beyond the paper (README, "Real sensors, a real actuator and plant limits"): every option
# below is off by default, the paper's ideal case, and every result is then unchanged.
actuator:                     # command -> delay -> saturation -> rate limit -> lag -> force
  bandwidth: 0.0              # Hz, first-order lag -3 dB (0 = none); e.g. 10-30 Hz for an
                              # electro-hydraulic actuator (assumed)
  rate_limit: 0.0             # N/s, slew limit of the applied force (0 = none)
  delay: 0                    # samples of pure delay before the actuator acts (0 = none)
bump_stop:                    # elastic stop beyond +/- travel_limit (jounce and rebound)
  enabled: false
  stiffness: 1.5e5            # k_bs, N/m, assumed: about 18 k_s, of the order of the tire
                              # (an elastomer jounce bumper's mean rate); stable at 1 kHz RK4
  damping: 500.0              # C_bs, N s/m, assumed (elastomer hysteresis); never pulls
tire:
  liftoff: false              # true: the tire pushes but cannot pull (F_dyn <= (m_c + m_w) g)

# Sprung-mass schedules selectable with --mass (values validated against the bounds above).
mass_schedules:
  nominal: {kind: constant, mass: 94.38}
  heavy: {kind: constant, mass: 154.3}
  ramp: {kind: ramp, mass_start: 94.38, mass_end: 154.3, t_start: 0.0, t_end: 1.0}
