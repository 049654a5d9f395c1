# The testbed's verdict: the plant every controller is judged on and the limits a run must
# keep. Checked by suspension_sim/evaluation/criteria.py; a bad value is refused naming this
# file and the field. The paper's own part of the experiment keeps the paper's plant and
# criteria (plant.yaml as it is, eqs. 9-10 on the scoring window); docs/model.md says what
# differs here and why.

# The physically valid plant: plant.yaml with these two options switched on.
plant:
  # The tire pushes but cannot pull: F_dyn stops at the static load (m_c + m_w) g. Without
  # it the linear tire holds the wheel down on a rough road, a force no tire can give.
  tire_liftoff: true
  # Elastic stops beyond +/- travel_limit (plant.yaml's bump_stop stiffness and damping):
  # a real suspension ends at a stop, not at an unbounded linear spring.
  bump_stop: true

# Every score of the verdict covers the whole run (no scoring window).
limits:
  # Road holding: rms F_dyn / F_static at most this (dimensionless). A third is the usual
  # road-holding criterion of the active-suspension literature (the tire load then stays
  # above zero about 99.7 % of the time for a Gaussian load); eq. 9's bound of 1 is three
  # times looser.
  fdyn_rms_ratio_max: 0.3333333333333333
  # Lift-off: the percentage of samples with the tire off the road, at most this (%). The
  # one-sided 3-sigma tail of a Gaussian load, 0.135 %: the lift-off that the road-holding
  # limit above itself admits (rms F_dyn a third of the static load). Zero would judge a
  # tail event: on ISO class B at 20 m/s the passive car lifts off on 2 of 10 road seeds.
  airborne_percent_max: 0.135
  # Travel: max |x_c - x_w| on discrete events (bump, sine) and travel_sigma times its rms
  # on random roads, over plant.yaml's travel_limit, at most this (dimensionless).
  travel_ratio_max: 1.0
  # The multiple of the rms travel that must stay within the limit on a random road.
  travel_sigma: 3.0
  # Actuator: the fraction of samples with the force at its limit, at most this.
  saturated_fraction_max: 0.01

# The tuner asks more than the verdict: no lift-off at all on its roads (a tail event
# pushed to its limit on a few road seeds is crossed on others), besides the margin of
# tune.yaml on every other limit.
tuning:
  airborne_percent_max: 0.0
