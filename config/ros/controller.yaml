# controller node parameters from config/controllers.yaml, as the node declares them.
# Generated: edit config/ and run `make ros-params`.
# tests/test_ros_params.py checks that the two agree.
controller:
  ros__parameters:
    model: quarter_car
    pid:
      kp: 5.4068
      ki: 3.2513
      kd: 0.0056
      error_signal: velocity
      mass_estimate: 94.38
      output_limit: 2000.0
    tdc:
      lp: 10.1409
      ld: 8.1413
      mass_estimate: 94.38
    nnc:
      lp: 10.1409
      ld: 8.1413
      mass_estimate: 94.38
      xi: 1200.0
      gamma_preset: project
      gamma:
      - 1.0
      - 0.0
      - 0.0
      - 1.0
      adaptation_sign: lyapunov
      centres:
      - -2.0
      - -1.0
      - 0.0
      - 1.0
      - 2.0
      width: 1.0
      weight_limit: 2.0
    tdannc:
      lp: 10.1409
      ld: 8.1413
      mass_estimate: 94.38
      xi: 1200.0
      gamma_preset: project
      gamma:
      - 100.0
      - 0.0
      - 0.0
      - 100.0
      adaptation_sign: lyapunov
      centres:
      - -2.0
      - -1.0
      - 0.0
      - 1.0
      - 2.0
      width: 1.0
      weight_limit: 2.0
    skyhook:
      c_sky: 2000.0
    smc:
      surface_slope: 10.0
      reaching_rate: 3.0
      boundary_layer: 0.05
      c_sky: 2000.0
      mass_estimate: 94.38
    lqr:
      weight_acceleration: 1.0
      weight_travel: 10000.0
      weight_tire: 100000.0
      weight_force: 1.0e-07
    lqg:
      weight_acceleration: 1.0
      weight_travel: 10000.0
      weight_tire: 100000.0
      weight_force: 1.0e-07
      road_roughness: 0.001024
      road_speed: 20.0
      accelerometer_noise: 0.0081
      travel_noise: 4.7e-05
      bias_drift: 0.001
      force_drift: 1000.0
    hinf:
      weight_comfort: 1.0
      weight_travel: 20.0
      weight_force: 0.001
      road_velocity: 0.1
      travel_noise: 0.001
      acceleration_noise: 0.1
    mpc:
      weight_acceleration: 1.0
      weight_travel: 10000.0
      weight_tire: 100000.0
      weight_force: 1.0e-07
      horizon: 40
      rate: 200.0
      slack_weight: 100000000.0
      max_iterations: 4000
    mpc_preview:
      weight_acceleration: 1.0
      weight_travel: 10000.0
      weight_tire: 100000.0
      weight_force: 1.0e-07
      horizon: 40
      rate: 200.0
      slack_weight: 100000000.0
      max_iterations: 4000
      preview_time: 0.2
    groundhook:
      c_gnd: 1500.0
    hybrid:
      c_sky: 2000.0
      c_gnd: 1500.0
      alpha: 0.5
    rate: 1000.0
    crossover: 0.3
    estimator: complementary
    measurement:
      passive: ideal
      pid: ideal
      tdc: ideal
      nnc: ideal
      tdannc: ideal
      skyhook: ideal
      smc: ideal
      lqr: ideal
      lqg: ideal
      hinf: ideal
      mpc: ideal
      mpc_preview: ideal
      groundhook: ideal
      hybrid: ideal
