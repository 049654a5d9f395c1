"""The testbed's criteria: whole-run scores, normalised constraints and the criteria file."""

from dataclasses import replace
import math

import numpy as np
import pytest
from suspension_msgs_py.config import ConfigError
from suspension_sim.evaluation import criteria as C
from suspension_sim.evaluation.batch import Member, run_batch
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario


def test_whole_run_scores_on_a_hand_computed_run():
    # Four samples: rms and peaks by hand; one sample at the static load (airborne), one
    # travel excursion beyond the 0.05 m limit lasting two samples (one contact).
    acc = np.array([1.0, -1.0, 1.0, -1.0])
    defl = np.array([0.0, 0.06, 0.07, 0.0])
    fdyn = np.array([0.0, 100.0, -100.0, 1000.0])
    scores = C.whole_run_scores(acc, defl, fdyn, fs=1000.0, static_load=1000.0,
                                travel_limit=0.05, saturated_samples=1)
    assert scores['acc_rms'] == pytest.approx(1.0)
    assert scores['fdyn_rms_ratio'] == pytest.approx(math.sqrt((2 * 100.0**2 + 1000.0**2) / 4)
                                                     / 1000.0)
    assert scores['fdyn_peak_ratio'] == pytest.approx(1.0)
    assert scores['fdyn_lift_ratio'] == pytest.approx(1.0)
    assert scores['travel_peak_ratio'] == pytest.approx(0.07 / 0.05)
    assert scores['travel_sigma_ratio'] == pytest.approx(
        3.0 * math.sqrt((0.06**2 + 0.07**2) / 4) / 0.05)
    assert scores['airborne_samples'] == 1 and scores['airborne_percent'] == 25.0
    assert scores['stop_contacts'] == 1
    assert scores['saturated_fraction'] == 0.25
    assert scores['samples'] == 4


def test_constraints_are_normalised_and_the_violation_sums_the_broken_ones():
    criteria = C.Criteria(airborne_percent_max=0.0)
    scores = {'fdyn_rms_ratio': 0.5, 'airborne_percent': 2.0, 'fdyn_lift_ratio': 1.0,
              'travel_peak_ratio': 0.5, 'travel_sigma_ratio': 1.5, 'saturated_fraction': 0.005}
    event = C.constraints(scores, False, criteria)
    assert event['road_holding'] == pytest.approx(0.5 / (1 / 3) - 1.0)
    assert event['lift_off'] == pytest.approx(2.0)
    assert event['travel'] == pytest.approx(-0.5)     # the peak on a discrete event
    assert event['actuator'] == pytest.approx(-0.5)
    assert C.broken(event) == ['road_holding', 'lift_off']
    assert float(C.violation(event)) == pytest.approx(0.5 + 2.0)
    random = C.constraints(scores, True, criteria)
    assert random['travel'] == pytest.approx(0.5)     # 3 sigma on a random road
    assert C.broken(random) == ['road_holding', 'lift_off', 'travel']
    # A margin tightens every limit.
    near = dict(scores, fdyn_rms_ratio=0.32)
    loose, tight = (C.constraints(near, False, criteria, margin=m) for m in (0.0, 0.05))
    assert tight['road_holding'] > 0 > loose['road_holding']
    # A lift-off limit above zero is normalised like the others; the tuner's own limit
    # (none at all) judges the same run infeasible.
    verdict = C.Criteria(airborne_percent_max=0.135, tuning_airborne_percent_max=0.0)
    rare = dict(scores, airborne_percent=0.1)
    assert C.constraints(rare, False, verdict)['lift_off'] == pytest.approx(0.1 / 0.135 - 1)
    assert C.constraints(rare, False, verdict, tuning=True)['lift_off'] == pytest.approx(0.1)
    # A NaN score is a violation, never feasible.
    assert math.isinf(float(C.violation(C.constraints(dict(scores, fdyn_rms_ratio=math.nan),
                                                      False, criteria))))


def test_the_batch_scores_equal_those_of_simulate():
    criteria = C.load_criteria()
    plant = criteria.plant(load_plant())
    bump = replace(load_scenario('bump'), duration=1.5, score_end=1.5)
    random = replace(load_scenario('random_d'), duration=1.0, score_end=1.0)
    members = [Member(scenario=s) for s in (bump, random)]
    batch = run_batch(None, 'tdannc', members, plant=plant, record=C.RECORDED)
    scores = C.batch_scores(batch, plant.step, plant.static_wheel_load, plant.travel_limit,
                            criteria)
    for i, scenario in enumerate((bump, random)):
        single = C.run_scores(run(scenario, 'tdannc', plant=plant), plant, criteria)
        for name, value in single.items():
            assert scores[name][i] == pytest.approx(value, rel=1e-9, abs=1e-12), name


def test_the_testbed_plant_switches_on_lift_off_and_the_stops(tmp_path):
    criteria = C.load_criteria()
    plant = criteria.plant(load_plant())
    assert plant.tire_liftoff and plant.bump_stop
    assert not load_plant().tire_liftoff   # the paper's plant is unchanged


def test_a_bad_criteria_file_is_refused_with_its_field(tmp_path):
    good = (C.config_dir() / 'criteria.yaml').read_text()
    bad = tmp_path / 'criteria.yaml'
    bad.write_text(good.replace('travel_sigma: 3.0', 'travel_sigma: -3.0'))
    with pytest.raises(ConfigError, match='travel_sigma'):
        C.load_criteria(bad)
    bad.write_text(good + 'extra: 1\n')
    with pytest.raises(ConfigError, match='extra'):
        C.load_criteria(bad)
