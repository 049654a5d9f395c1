# suspension study: the Monte Carlo robustness atlas. Checked by
# suspension_sim/app/study_config.py; a bad value is refused naming this file and the field.
#
# Every controller runs every condition. A condition is the nominal point below with one
# axis moved (the degradation curves), or a cell of the map grid (which controller wins
# where); each condition runs `replicates` times with other road seeds and plant draws.
# Seeds depend only on the condition and replicate, never on the controller or the worker:
# every controller meets the same roads and plants, and the results do not depend on the
# number of workers.

controllers: [passive, pid, tdc, nnc, tdannc, skyhook]
# Sim time of each run (s) and its scoring window: the whole run.
duration: 5.0
# Runs per condition (road seeds seed + 0 .. replicates - 1), integer >= 1.
replicates: 4
# Base seed of the road and of the plant-parameter draws (integer >= 0).
seed: 1
# The nominal point every axis moves from.
nominal:
  road_class: D             # ISO 8608 class (A-H)
  speed: 20.0               # m/s
  mass_estimate_ratio: 1.0  # M_bar / nominal m_c (laws with a mass estimate)
  sprung_mass: 94.38        # m_c, kg, within plant.yaml's bounds
  parameter_spread: 0.0     # +/- fraction on k_s, C_s, k_t and friction (uniform draws)
  sensor_noise: 0.0         # 0: ideal sensors, every law reads the true state (the paper);
                            # s > 0: config/sensors/realistic.yaml, every stage, with its
                            # noise densities times s (0..100), seeded with the road seed,
                            # and every law reading its estimated body position and velocity
                            # (as `experiment --realistic`)
  actuator_bandwidth: 0.0   # Hz, first-order lag (0..1e4); 0 = none, the plant's ideal
                            # actuator. Replaces plant.yaml's actuator.bandwidth
  actuator_delay: 0         # samples of pure delay, integer 0..1000 (replaces plant.yaml's)
# The values each axis takes (degradation curves). An axis is a name here plus its effect in
# suspension_sim/evaluation/study_runs.py; the curves are drawn in the order given (so 0 Hz,
# the ideal actuator, comes before the slowest one).
axes:
  mass_estimate_ratio: [0.6, 0.8, 1.0, 1.25, 1.5]
  sprung_mass: [94.38, 110.0, 125.0, 140.0, 154.3]
  parameter_spread: [0.0, 0.1, 0.2, 0.3]
  road_class: [A, B, C, D, E]
  speed: [10.0, 20.0, 30.0]
  sensor_noise: [0.0, 0.5, 1.0, 2.0, 4.0]
  actuator_bandwidth: [0.0, 5.0, 10.0, 20.0, 50.0]
  actuator_delay: [0, 1, 2, 5, 10]
# The 2-D grid of the "which controller wins where" map: two axes and their values.
map:
  x: road_class
  x_values: [A, B, C, D, E]
  y: sprung_mass
  y_values: [94.38, 125.0, 154.3]
# Runs per Dask task (one batch), integer >= 1: larger batches amortise numpy's per-call cost.
batch_size: 48
# Times a task is retried after an exception (a worker that dies is handled by the scheduler).
retries: 2
# Wall-time limit of a whole study, s: a hung cluster fails the study instead of waiting.
timeout: 3600.0
# --quick: the same axes with fewer values, two replicates and short runs (make test).
quick:
  duration: 0.5
  replicates: 2
  axes:
    mass_estimate_ratio: [0.8, 1.25]
    sprung_mass: [94.38, 154.3]
    parameter_spread: [0.0, 0.2]
    road_class: [C, E]
    speed: [10.0, 30.0]
    sensor_noise: [0.0, 1.0]
    actuator_bandwidth: [0.0, 20.0]
    actuator_delay: [0, 5]
  map:
    x: road_class
    x_values: [B, D]
    y: sprung_mass
    y_values: [94.38, 154.3]
