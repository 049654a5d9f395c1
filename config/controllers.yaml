# Controller gains. The paper's printed values are the defaults where they work; where the
# benchmark specification (SPEC section 3) shows a printed value cannot work, the project
# default is used and the printed value stays selectable by name (see README, Controllers).
# Each gain's meaning, type and admissible range is documented in the controller's module.

passive: {}

pid:
  kp: 5.4068                # paper (PSO)
  ki: 3.2513                # paper (PSO)
  kd: 0.0056                # paper (PSO)
  error_signal: velocity    # 'velocity' (project default) or 'displacement'
  mass_estimate: 94.38      # M_bar, kg: F = M_bar * u (acceleration-level reading)
  output_limit: 2000.0      # N; the integral is clamped with it (anti-windup)

tdc:
  lp: 10.1409               # Lambda_p, 1/s^2 (paper)
  ld: 8.1413                # Lambda_d, 1/s (paper)
  mass_estimate: 94.38      # M_bar, kg; must lie in (0, 2 m_c) over the whole mass range

nnc:
  lp: 10.1409
  ld: 8.1413
  mass_estimate: 94.38
  xi: 1200.0                # adaptation rate (paper)
  gamma_preset: project     # 'project': use gamma below; 'paper': [[0, 1000], [1000, 0]]
  gamma: [1.0, 0.0, 0.0, 1.0]    # row-major 2x2; NNC default diag(1, 1) (SPEC section 3)
  adaptation_sign: lyapunov # 'lyapunov': +xi E^T P B h; 'paper': eq. 29 as printed (-xi)
  centres: [-2.0, -1.0, 0.0, 1.0, 2.0]   # c_j, one per node, in every input dimension
  width: 1.0                # b

tdannc:
  lp: 10.1409
  ld: 8.1413
  mass_estimate: 94.38
  xi: 1200.0
  gamma_preset: project
  gamma: [100.0, 0.0, 0.0, 100.0]  # diag(100, 100): the largest stable size (SPEC section 3)
  adaptation_sign: lyapunov
  centres: [-2.0, -1.0, 0.0, 1.0, 2.0]
  width: 1.0

skyhook:
  c_sky: 2000.0             # N s/m, F = -c_sky x_c' (beyond the paper; assumed)
