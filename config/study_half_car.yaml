# suspension study --model half_car: the robustness atlas on the half car
# (config/half_car.yaml; docs/half-car.md). Checked by suspension_sim/app/study_config.py
# as study.yaml is; a field the half car does not have is refused naming this file.
#
# The half car runs in the model runner: ideal sensors, each corner its own law (the
# quarter-car laws below, each on its corner's share of the body) or one vehicle law over
# both actuators (vehicle_lqr, vehicle_mpc, vehicle_mpc_preview). Its axes are each
# corner's M_bar, its load, the road class and the speed (the rear wheel meets the road a
# wheelbase / speed later); it has no parameter draws, sensor or actuator axes and no
# shared settings.
# Comfort is the Wk rms heave acceleration over passive's (same condition and road seed);
# a run keeps every limit when every channel stays finite, each corner's deflection stays
# within its travel limit and no tire's dynamic load reaches its static load.
model: half_car
controllers: [passive, skyhook, tdc, tdannc, vehicle_lqr]
# Sim time of each run (s); every score covers the whole run.
duration: 4.0
# Paired road seeds per condition, integer >= 1. 20 is the least the verdicts are made on.
replicates: 20
# Base seed of the roads (integer >= 0).
seed: 1
# An axis is inert when no controller's paired change of a comfort or road-holding score
# (heave and pitch Wk rms, front and rear rms F_dyn / F_static) from the nominal point both
# has a 95 % CI excluding 0 and reaches this fraction of its nominal value.
relevant_change: 0.02
nominal:
  mass_estimate_ratio: 1.0  # x each corner's M_bar (its share of the nominal m_s); laws
                            # without an M_bar (skyhook, the vehicle laws) ignore it
  sprung_mass: 690.0        # m_s, kg, within half_car.yaml's bounds (690..890)
  road_class: B             # ISO 8608 class (A-H)
  speed: 20.0               # m/s
axes:
  mass_estimate_ratio: [0.6, 0.8, 1.0, 1.25, 1.6]
  sprung_mass: [690.0, 790.0, 890.0]
  road_class: [A, B, C, D]
  speed: [5.0, 10.0, 20.0, 30.0]
map:
  x: road_class
  x_values: [A, B, C, D]
  y: speed
  y_values: [10.0, 20.0, 30.0]
# Runs per Dask task (one batch), integer >= 1.
batch_size: 48
# Times a task is retried after an exception.
retries: 2
# Wall-time limit of a whole study, s.
timeout: 3600.0
# --quick: every axis off the nominal once, 3 replicates and short runs.
quick:
  duration: 0.5
  replicates: 3
  axes:
    mass_estimate_ratio: [0.6, 1.6]
    sprung_mass: [890.0]
    road_class: [D]
    speed: [30.0]
  map:
    x: road_class
    x_values: [A, B]
    y: speed
    y_values: [20.0]
