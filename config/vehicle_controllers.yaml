# Defaults of the vehicle laws: one law over every actuator of a vehicle model (the half car's
# two), beside the quarter-car laws of controllers.yaml that run one per corner
# (docs/half-car.md, "Vehicle laws"). Each gain's type and range: its GainSpec in
# suspension_control/vehicle.py, vehicle_lqr.py and vehicle_mpc.py; a bad value is refused
# naming this file and the gain. `suspension simulate --model half_car --controller NAME`.
vehicle_lqr:                  # multi-input LQR on the linear half car (vehicle_lqr.py)
  weight_heave: 1.0           # q_z, 1/(m/s^2)^2
  weight_pitch: 1.0           # q_p, 1/(rad/s^2)^2: 1 rad/s^2 of pitch as 1 m/s^2 of heave
  weight_travel: 2.0e+3       # q_t, 1/m^2, each corner (chosen on the half car's bump: the
                              # quarter car's 1e4 makes the LQR worse than passive there)
  weight_tire: 1.0e+4         # q_d, 1/m^2, each corner (chosen with q_t)
  weight_force: 1.0e-7        # r, 1/N^2, each actuator: 3 kN as 1 m/s^2 (the quarter car's)

vehicle_mpc:                  # constrained multi-input MPC, OSQP (vehicle_mpc.py)
  weight_heave: 1.0           # the multi-input LQR's weights
  weight_pitch: 1.0
  weight_travel: 2.0e+3
  weight_tire: 1.0e+4
  weight_force: 1.0e-7
  horizon: 40                 # steps of the MPC's own period: 0.2 s at 200 Hz (the quarter car's)
  rate: 200.0                 # Hz, the MPC's solve rate (the quarter car's)
  slack_weight: 1.0e+8        # weight of the travel constraint's slack (the quarter car's)
  max_iterations: 4000        # OSQP's iteration limit per solve (the quarter car's)

vehicle_mpc_preview:          # the multi-input MPC told the road ahead (vehicle_mpc.py)
  weight_heave: 1.0           # the MPC's gains, the same defaults
  weight_pitch: 1.0
  weight_travel: 2.0e+3
  weight_tire: 1.0e+4
  weight_force: 1.0e-7
  horizon: 40
  rate: 200.0
  slack_weight: 1.0e+8
  max_iterations: 4000
  preview_time: 0.2           # s of road seen ahead of the front wheel (the quarter car's)
  wheelbase_preview: true     # the rear road from the front wheel's measured road, delayed by
                              # the wheelbase over the speed (needs no sensor ahead)
