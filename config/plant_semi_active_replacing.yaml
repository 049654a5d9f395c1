# The plant of plant.yaml with a semi-active damper that REPLACES the passive one
# (docs/model.md, "A damper that replaces the passive one"): the car's own damper is taken
# out and the controllable damper spans 200-3000 N s/m, the layout of a production car with
# continuously variable dampers. plant_semi_active.yaml keeps the passive damper beside it
# instead. `suspension simulate --plant config/plant_semi_active_replacing.yaml`. Every
# other value is plant.yaml's (tests/test_semi_active.py checks it).
# Nonlinear quarter car, paper eqs. 1-6 and Table 1; values the paper leaves out are pinned
# by the benchmark specification (marked "assumed"). SI units throughout.
sprung_mass: 94.38            # m_c nominal, kg (Table 1)
sprung_mass_min: 94.38        # m_c lower bound for the uncertainty study, kg (assumed)
sprung_mass_max: 154.3        # m_c upper bound, kg (assumed)
unsprung_mass: 23.92          # m_w, kg (Table 1)
spring_linear: 8400.0         # k_s, N/m (Table 1, c_c)
spring_cubic: 1.0e6           # k_ns, N/m^3 (assumed)
damping_extension: 0.0        # C_s1, N s/m: taken out (plant.yaml: 800, assumed)
damping_compression: 0.0      # C_s2, N s/m: taken out (plant.yaml: 600, assumed)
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

# Upper bounds every value of a physical scale above and below is checked against: beyond
# one, the file is refused in one line naming the field. Each is far beyond any road
# vehicle, so only a typo or a unit slip reaches it (a body friction of 1e30 N once ran to
# non-finite scores). A value within them can still be too stiff for the step; such a run
# ends with status 1 naming the likely field (suspension_sim/evaluation/nonfinite.py).
upper_bounds:
  mass: 1.0e4                 # kg, every sprung mass (nominal, bounds, schedules): a quarter
                              # of a 40 t truck
  unsprung_mass: 2.0e3        # kg: 4x a heavy truck's wheel end (about 500 kg)
  spring_linear: 1.0e7        # N/m: 50x a heavy truck's suspension spring (about 2e5)
  spring_cubic: 1.0e10        # N/m^3: 1.25 MN at 5 cm, far past any progressive spring
  damping: 1.0e5              # N s/m, damping_extension and damping_compression: 10x a
                              # heavy truck's damper
  tire_stiffness: 1.0e7       # N/m: 5x a heavy truck tire (about 2e6)
  tire_damping: 1.0e5         # N s/m: 1000x a tire's own damping
  friction_force: 1.0e4       # N, both friction terms: 10x the body's weight; friction that
                              # strong locks any suspension
  friction_scaling: 1.0e5     # s/m, both: tanh reaches 0.76 at 10 um/s, a step at rest
  actuator_force_limit: 1.0e5 # N: 10 t at 1 g, beyond any vehicle actuator
  actuator_rate_limit: 1.0e9  # N/s: 1e5 N in 0.1 ms, faster than any actuator
  bump_stop_stiffness: 1.0e7  # N/m: 5x a truck tire; stiffer is a rigid stop
  bump_stop_damping: 1.0e5    # N s/m: as the suspension dampers
  gravity: 100.0              # m/s^2: 10 g; this plant runs on the Earth (9.81)

# Beyond the paper (README, "Real sensors, a real actuator and plant limits"): every option
# below is off by default, the paper's ideal case, and every result is then unchanged.
actuator:                     # command -> delay -> saturation -> rate limit -> lag -> force
  bandwidth: 0.0              # Hz, first-order lag -3 dB (0 = none); e.g. 10-30 Hz for an
                              # electro-hydraulic actuator (assumed)
  rate_limit: 0.0             # N/s, slew limit of the applied force (0 = none)
  delay: 0                    # samples of pure delay before the actuator acts (0 = none)
  kind: semi_active           # active: a force actuator (F of either sign); semi_active: a
                              # controllable damper in place of the passive one, F = -c d', c
                              # in [damping_min, damping_max] (docs/model.md); it needs
                              # bandwidth and rate_limit 0 (its lag is response_time)
  damping_min: 200.0          # c_min, N s/m (assumed): the damper's soft end, a third of the
                              # passive damper it replaces (600-800 N s/m)
  damping_max: 3000.0         # c_max, N s/m (assumed): 15x the soft end, a continuously
                              # variable damper's range; the skyhook's 2000 N s/m fits inside
  response_time: 0.01         # s, semi_active only: first-order time constant of the damping
                              # (assumed: 10 ms, a magnetorheological or fast solenoid valve's
                              # order; 0 = none)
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
