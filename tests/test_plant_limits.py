"""The actuator's dynamics and the plant's limits, each measured; off, nothing changes."""

from dataclasses import replace
import math

import numpy as np
import pytest
from suspension_msgs_py.config import ConfigError, Fields
from suspension_sim.evaluation.scores import limit_counts
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant, parse_limits, PlantParams
from suspension_sim.plant import accelerations, actuate, Actuator, bump_stop_force, tire_load
from suspension_sim.scenario import load_scenario

P = PlantParams()


def test_defaults_are_the_paper_plant():
    plant = load_plant()
    assert (plant.actuator_bandwidth, plant.actuator_rate_limit, plant.actuator_delay) == (
        0.0, 0.0, 0)
    assert not plant.bump_stop and not plant.tire_liftoff
    actuator = Actuator(plant)
    for command in (12.5, 2500.0, -1e9, math.nan):
        assert actuator.apply(command) == actuate(command, plant.actuator_force_limit) or \
            math.isnan(command)


def test_lag_step_response_has_the_configured_time_constant():
    bandwidth = 15.0
    actuator = Actuator(replace(P, actuator_bandwidth=bandwidth))
    applied = np.array([actuator.apply(1000.0).applied for _ in range(100)])
    k = np.arange(1, 101)
    # Time constant from every sample: y_k = F (1 - exp(-k h / tau)).
    tau = -k * P.step / np.log(1.0 - applied / 1000.0)
    assert tau == pytest.approx(1.0 / (2.0 * math.pi * bandwidth), rel=1e-9)
    assert applied[9] < 1000.0 * (1 - math.exp(-1)) < applied[10]   # 63 % at tau = 10.6 ms


def test_rate_limit_holds_in_closed_loop_and_binds():
    rate = 2.0e4
    plant = replace(load_plant(), actuator_rate_limit=rate)
    force = run('bump', 'tdc', plant=plant)['force']
    slew = np.abs(np.diff(force)) / plant.step
    assert slew.max() <= rate * (1 + 1e-12)
    assert np.count_nonzero(slew > 0.999 * rate) > 10      # it did limit


def test_pure_delay_shifts_the_applied_force():
    actuator = Actuator(replace(P, actuator_delay=3))
    commands = [100.0, 200.0, 3000.0, 400.0, 500.0, 600.0]
    applied = [actuator.apply(c).applied for c in commands]
    assert applied == [0.0, 0.0, 0.0, 100.0, 200.0, 2000.0]   # delayed, then saturated
    assert actuator.apply(1.0, commit=False).applied == 400.0
    assert actuator.apply(1.0).applied == 400.0


def test_bump_stop_engages_at_the_limit_and_never_pulls():
    limit, k_bs, c_bs = 0.05, 1.5e5, 500.0
    assert bump_stop_force(limit, 1.0, limit, k_bs, c_bs) == 0.0
    assert bump_stop_force(-limit, -1.0, limit, k_bs, c_bs) == 0.0
    assert bump_stop_force(limit + 1e-3, 0.0, limit, k_bs, c_bs) == pytest.approx(150.0)
    assert bump_stop_force(-limit - 1e-3, 0.0, limit, k_bs, c_bs) == pytest.approx(-150.0)
    # Leaving fast: the damper would pull; the stop only stops pushing.
    assert bump_stop_force(limit + 1e-3, -1.0, limit, k_bs, c_bs) == 0.0
    with_stop = replace(P, bump_stop=True, bump_stop_stiffness=k_bs, bump_stop_damping=c_bs)
    state = (limit + 2e-3, 0.0, 0.0, 0.0)
    free = accelerations(state, 0.0, 0.0, 0.0, P.sprung_mass, P)
    stopped = accelerations(state, 0.0, 0.0, 0.0, P.sprung_mass, with_stop)
    assert (free[0] - stopped[0]) * P.sprung_mass == pytest.approx(300.0)


def test_bump_stop_contacts_counted_and_travel_bounded():
    plant = replace(load_plant(), travel_limit=0.02)
    free = run('bump', 'passive', plant=plant)
    stopped = run('bump', 'passive', plant=replace(plant, bump_stop=True))
    assert free.counts['stop_contacts'] >= 1 and stopped.counts['stop_contacts'] >= 1
    over_free = np.abs(free['deflection']).max() - 0.02
    over_stopped = np.abs(stopped['deflection']).max() - 0.02
    assert 0.0 < over_stopped < 0.8 * over_free


def test_liftoff_where_the_static_load_is_exceeded():
    lifting = replace(P, tire_liftoff=True)
    static = (P.sprung_mass + P.unsprung_mass) * P.gravity
    below = (0.0, 0.0, 0.5 * static / P.tire_stiffness, 0.0)     # F_dyn = static / 2
    above = (0.0, 0.0, 2.0 * static / P.tire_stiffness, 0.0)     # F_dyn = 2 static
    assert tire_load(below, 0.0, 0.0, lifting) == tire_load(below, 0.0, 0.0, P)
    assert tire_load(above, 0.0, 0.0, lifting) == pytest.approx(static)
    assert tire_load(above, 0.0, 0.0, lifting, 154.3) == pytest.approx(
        (154.3 + P.unsprung_mass) * P.gravity)               # at the sprung mass used
    acc_w = accelerations(above, 0.0, 0.0, 0.0, P.sprung_mass, lifting)[1]
    spring = P.spring_linear * -above[2] + P.spring_cubic * -above[2] ** 3
    assert acc_w == pytest.approx((spring - static) / P.unsprung_mass)   # free flight


def test_liftoff_in_a_run_keeps_the_total_tire_force_nonnegative():
    plant = replace(load_plant(), tire_liftoff=True)
    road = replace(load_scenario('random_d'), duration=2.0, score_end=2.0)
    linear = run(road, 'passive', plant=replace(plant, tire_liftoff=False))
    lifted = run(road, 'passive', plant=plant)
    static = (lifted['sprung_mass'] + plant.unsprung_mass) * plant.gravity
    assert np.any(linear['tire_load'] > static)          # the linear tire pulled
    assert np.all(static - lifted['tire_load'] >= 0.0)
    assert lifted.counts['airborne_samples'] > 0


def test_limit_counts_on_crafted_signals():
    defl = np.array([0.0, 0.06, 0.07, 0.0, -0.06, 0.0, 0.051])
    counts = limit_counts(defl, np.array([0.0, 2000.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 94.38,
                          23.92, 9.81, 0.05)
    assert counts == {'stop_contacts': 3, 'airborne_samples': 1}


def test_limit_fields_validated():
    assert parse_limits(Fields({}, 'p.yaml'))['actuator_delay'] == 0
    with pytest.raises(ConfigError, match='p.yaml: actuator.bandwidth'):
        parse_limits(Fields({'actuator': {'bandwidth': -1.0}}, 'p.yaml'))
    with pytest.raises(ConfigError, match='p.yaml: bump_stop.stifness: unknown field'):
        parse_limits(Fields({'bump_stop': {'stifness': 1.0}}, 'p.yaml'))
    values = parse_limits(Fields({'bump_stop': {'enabled': True, 'stiffness': 2e5}}, 'p.yaml'))
    assert values['bump_stop'] and values['bump_stop_stiffness'] == 2e5
