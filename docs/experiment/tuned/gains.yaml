# Gains tuned by suspension tune (a controllers.yaml section per controller);
# use with: suspension simulate --controller NAME --gains FILE.
# passive: comfort objective 1.78158 (printed gains 1.78158), 0 evaluations
# pid: comfort objective 1.57304 (printed gains 1.75337), 384 evaluations
# tdc: comfort objective 20.9155 (printed gains 27.4085), 384 evaluations
# nnc: comfort objective 1.45735 (printed gains 3.56308), 384 evaluations
# tdannc: comfort objective 27.5948 (printed gains 30.4727), 384 evaluations
# skyhook: comfort objective 1.62501 (printed gains 2.60625), 384 evaluations
passive: {}
pid:
  kp: 0.10005954824335339
  ki: 1.0381594065462605
  kd: 0.00017445163500698298
  error_signal: velocity
  mass_estimate: 94.38
  output_limit: 2000.0
tdc:
  lp: 1741.8460866379244
  ld: 1.7066477439037433
  mass_estimate: 94.38
nnc:
  lp: 12.946986513673338
  ld: 0.15912399885084066
  mass_estimate: 94.38
  xi: 324.0330730916536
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
  lp: 111.68912346522399
  ld: 4.917358529308008
  mass_estimate: 94.38
  xi: 184.7573566876371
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
  c_sky: 201.91329366544133
