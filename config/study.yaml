# suspension study: the Monte Carlo robustness atlas. Checked by
# suspension_sim/app/study_config.py; a bad value is refused naming this file and the field.
#
# Every controller runs every condition on the testbed's plant (config/criteria.yaml: tire
# lift-off and bump stops) and is scored over the whole run. A condition is the nominal
# point below with one axis moved (the degradation curves), or a cell of the map grid
# (which controller wins where); each condition runs `replicates` times, one road seed each
# (seed + 0 .. replicates - 1) with its plant draws and sensor noise. Seeds depend only on
# the condition and replicate, never on the controller or the worker: every controller meets
# the same roads, plants and noise (paired comparisons), and the results do not depend on
# the number of workers or the batching. docs/atlas.md says how the atlas is read.

controllers: [passive, pid, tdc, nnc, tdannc, skyhook, smc, lqr, lqg, hinf, mpc, mpc_preview,
              groundhook, hybrid]
# The paper's setting of its comparison: these laws also run with the Lambda_p, Lambda_d
# and M_bar (lp, ld, mass_estimate) of `shared_from` from the gains in use, as labels
# <law>_shared beside each law fully tuned.
shared: [tdc, nnc]
shared_from: tdannc
# Sim time of each run (s); every score covers the whole run.
duration: 4.0
# Paired road seeds per condition, integer >= 1. 20 is the least the verdicts are made on.
replicates: 20
# Base seed of the road and of the plant-parameter draws (integer >= 0).
seed: 1
# An axis is inert when no controller's paired change of Wk rms acceleration from the
# nominal point both has a 95 % CI excluding 0 and reaches this fraction of its nominal
# value (dimensionless, 0 < x <= 1).
relevant_change: 0.02
# The nominal point every axis moves from: ISO class B at 20 m/s, where the passive car
# keeps every limit (class D at 20 m/s is outside the model's validity: the passive car
# itself breaks the road-holding and travel limits there).
nominal:
  road_class: B             # ISO 8608 class (A-H)
  speed: 20.0               # m/s
  mass_estimate_ratio: 1.0  # x each law's own M_bar (the mass_estimate of its gains)
  sprung_mass: 94.38        # m_c, kg, within plant.yaml's bounds
  parameter_spread: 0.0     # +/- fraction on k_s, C_s, k_t and friction (uniform draws)
  accel_noise_density: 0.0  # ug/sqrt(Hz) of the body accelerometer. 0: ideal sensors, every
                            # law reads the true state (the paper). > 0: the sensors of
                            # config/sensors/realistic.yaml, every stage (bias, 70 Hz
                            # low-pass, range, resolution, delay), the body accelerometer's
                            # noise density replaced by this value, the deflection sensor
                            # kept at its own (fixed), seeded with the road seed, and every
                            # law reading its estimated body position and velocity
  actuator_bandwidth: 0.0   # Hz, first-order lag (0..1e4); 0 = none, the plant's ideal
                            # actuator. Replaces plant.yaml's actuator.bandwidth
  actuator_delay: 0.0       # ms of pure delay, a whole number of plant steps (replaces
                            # plant.yaml's)
# The values each axis takes (degradation curves), drawn in the order given. The noise
# densities run from a good MEMS part (10 ug/sqrt(Hz)) through the data sheet's 37 to a poor
# one (1 mg/sqrt(Hz)); the report gives each one's rms in m/s^2.
axes:
  mass_estimate_ratio: [0.6, 0.8, 1.0, 1.25, 1.6]
  sprung_mass: [94.38, 125.0, 154.3]
  parameter_spread: [0.0, 0.1, 0.2, 0.3]
  road_class: [A, B, C, D]
  speed: [5.0, 10.0, 20.0, 30.0]
  accel_noise_density: [0.0, 10.0, 37.0, 100.0, 300.0, 1000.0]
  actuator_bandwidth: [0.0, 50.0, 20.0, 10.0]
  actuator_delay: [0.0, 2.0, 5.0, 10.0]
# The 2-D grid of the "which controller wins where" map: two axes and their values.
map:
  x: road_class
  x_values: [A, B, C, D]
  y: speed
  y_values: [5.0, 10.0, 20.0, 30.0]
# Runs per Dask task (one batch), integer >= 1: larger batches amortise numpy's per-call cost.
batch_size: 48
# Times a task is retried after an exception (a worker that dies is handled by the scheduler).
retries: 2
# Wall-time limit of a whole study, s: a hung cluster fails the study instead of waiting.
timeout: 3600.0
# --quick (make test): every axis off the nominal once (M_bar both ways), 3 replicates and
# short runs: the whole pipeline in seconds. Too few seeds for a verdict; the report says so.
quick:
  # The paper's laws only (the suite's time); the full atlas studies every law above.
  controllers: [passive, pid, tdc, nnc, tdannc, skyhook]
  duration: 0.5
  replicates: 3
  axes:
    mass_estimate_ratio: [0.6, 1.6]
    sprung_mass: [154.3]
    parameter_spread: [0.3]
    road_class: [D]
    speed: [30.0]
    accel_noise_density: [1000.0]
    actuator_bandwidth: [10.0]
    actuator_delay: [10.0]
  map:
    x: road_class
    x_values: [A, B]
    y: speed
    y_values: [20.0]
