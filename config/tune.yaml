# suspension tune: gain tuning by particle swarm (pymoo), as the paper tuned its gains.
# Every controller gets the same roads, budget, swarm size and seed. Checked by
# suspension_sim/app/tune_config.py; a bad value is refused naming this file and the field.

# Scenarios (config/scenarios) the objective runs each candidate on: the paper's four roads.
roads: [bump, bump_plus25, sine, random_d]
# Weight of each road's term in the weighted sum (dimensionless, >= 0, one per road).
road_weights: [1.0, 1.0, 1.0, 1.0]
# Candidate gain sets evaluated per controller (each runs every road): the budget, integer,
# rounded down to whole generations of `population`.
# 384 = 8 generations of 48 particles. A generation is one batch of 48 x 4 runs, whose cost
# hardly depends on its size (numpy call overhead): 8 generations take about a minute.
budget: 384
# Particles per generation (PSO swarm size, NSGA-II population), integer >= 4.
population: 48
# The experiment's --quick tune (make test): the same swarm, seed and box over two short
# roads with a smaller budget; it shows the stage works, not which gains are best.
quick:
  roads: [bump, random_d]
  road_weights: [1.0, 1.0]
  budget: 32
  population: 16
# Seed of the swarm's initial positions and velocities (integer >= 0); the same for every
# controller, so that no controller gets luckier draws.
seed: 1
# Weight of a constraint violation (dimensionless, >= 0): each road adds
# penalty * (max|x_c - x_w| / travel_limit - 1) when the travel limit of plant.yaml is
# exceeded (eq. 10) and penalty * (F_dyn / ((m_c + m_w) g) - 1) when the tire load exceeds
# the static wheel load (eq. 9).
penalty: 10.0
# F_dyn of eq. 9: rms (as the paper states it, and scores.constraint_checks) or peak
# (max |F_dyn|: the tire never leaves the road; the class D road at 20 m/s exceeds it
# several times even with the passive suspension, so its penalty would swamp the comfort).
tire_check: rms
# Objective value given to a candidate whose run is not finite or whose gains are refused.
failure_value: 1000.0
# pymoo PSO coefficients (pymoo defaults): inertia w, cognitive c1, social c2; adaptive lets
# pymoo adapt them during the run (Zhan et al. 2009, pymoo's default).
pso:
  w: 0.9
  c1: 2.0
  c2: 2.0
  adaptive: true
# The gains searched per controller: [low, high, scale] with scale log or linear, in the
# gain's unit (suspension_control/*.py). Gains not listed keep their controllers.yaml value
# (M_bar stays the nominal mass: it is a model estimate, not a tuning knob; the RBF layout
# and Gamma stay the paper's). The printed gains, clipped into the box, are one particle of
# the initial swarm for every controller.
space:
  passive: {}
  pid:
    kp: [0.1, 500.0, log]       # 1/s on the velocity error
    ki: [0.01, 500.0, log]      # 1/s^2
    kd: [0.0001, 1.0, log]      # dimensionless
  tdc:
    lp: [0.1, 2000.0, log]      # Lambda_p, 1/s^2
    ld: [0.1, 500.0, log]       # Lambda_d, 1/s
  nnc:
    lp: [0.1, 2000.0, log]
    ld: [0.1, 500.0, log]
    xi: [1.0, 100000.0, log]    # adaptation rate
  tdannc:
    lp: [0.1, 2000.0, log]
    ld: [0.1, 500.0, log]
    xi: [1.0, 100000.0, log]
  skyhook:
    c_sky: [10.0, 20000.0, log]  # N s/m
