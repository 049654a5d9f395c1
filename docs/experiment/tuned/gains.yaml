# Gains tuned by suspension tune (a controllers.yaml section per controller);
# use with: suspension simulate --controller NAME --gains FILE.
# passive: J 1 (feasible; printed gains 1), 0 evaluations
# pid: J 0.855458 (feasible; printed gains 0.986872), 1600 evaluations
# tdc: J 0.908346 (feasible; printed gains 0.185174), 1536 evaluations
# nnc: J 0.916066 (feasible; printed gains 1.02887), 992 evaluations
# tdannc: J 0.928866 (feasible; printed gains 0.508418), 1984 evaluations
# skyhook: J 0.915116 (feasible; printed gains 0.936507), 1120 evaluations
# smc: J 0.589657 (infeasible, violation 0.815; printed gains 0.387872), 1344 evaluations
# lqr: J 0.863876 (feasible; printed gains 0.785561), 1312 evaluations
# lqg: J 0.831358 (feasible; printed gains 0.786621), 1824 evaluations
# hinf: J 0.859145 (feasible; printed gains 0.270006), 2112 evaluations
# mpc: J 0.88719 (feasible; printed gains 0.828654), 1248 evaluations
# mpc_preview: J 0.655459 (feasible; printed gains 0.697643), 1696 evaluations
# groundhook: J 1.00518 (feasible; printed gains 1.54986), 672 evaluations
# hybrid: J 0.915477 (feasible; printed gains 1.32705), 1568 evaluations
passive: {}
pid:
  kp: 27.933210730965502
  ki: 0.9248041050876006
  kd: 0.11552132086181327
  error_signal: velocity
  mass_estimate: 94.38
  output_limit: 2000.0
tdc:
  lp: 4.024937773448509
  ld: 0.1127434235881315
  mass_estimate: 2.586821560136082
nnc:
  lp: 0.46787423954073
  ld: 85.83599227378757
  mass_estimate: 29.853390598245017
  xi: 14.414718337739625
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
  lp: 5.345162845087921
  ld: 1.8996275320794702
  mass_estimate: 2.5773297121501413
  xi: 1.1123982948097975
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
  c_sky: 2583.293799091983
smc:
  surface_slope: 2.817007012072789
  reaching_rate: 0.1550470077408457
  boundary_layer: 0.03542203219622307
  c_sky: 8199.015070557503
  mass_estimate: 94.38
lqr:
  weight_acceleration: 1.0
  weight_travel: 5508.004389048858
  weight_tire: 275927.64763131115
  weight_force: 4.44222737332165e-09
lqg:
  weight_acceleration: 1.0
  weight_travel: 578.5522309672415
  weight_tire: 231471.38420434395
  weight_force: 1.24570723581683e-07
  road_roughness: 0.001024
  road_speed: 20.0
  accelerometer_noise: 0.0081
  travel_noise: 4.7e-05
  bias_drift: 0.001
  force_drift: 24.028903605730502
hinf:
  weight_comfort: 1.0
  weight_travel: 13.568516301704273
  weight_force: 0.011411424373010518
  road_velocity: 0.1
  travel_noise: 0.00019069866177500778
  acceleration_noise: 0.01013108178550653
mpc:
  weight_acceleration: 1.0
  weight_travel: 12660.164180122874
  weight_tire: 181655.51877669923
  weight_force: 7.193848165413869e-07
  horizon: 40
  rate: 200.0
  slack_weight: 100000000.0
  max_iterations: 4000
mpc_preview:
  weight_acceleration: 1.0
  weight_travel: 52.57245974434582
  weight_tire: 41845.589960560654
  weight_force: 4.654601092412257e-09
  horizon: 40
  rate: 200.0
  slack_weight: 100000000.0
  max_iterations: 4000
  preview_time: 0.2
groundhook:
  c_gnd: 10.000703222787585
hybrid:
  c_sky: 2632.875148045368
  c_gnd: 15.027034533511458
  alpha: 0.9791038238452072
