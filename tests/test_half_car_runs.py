"""The half car in closed loop: one run, a batch, a law per corner, its scores, the CLI."""

from dataclasses import replace
import json

import numpy as np
from numpy.testing import assert_allclose
import pytest
from suspension_control.base import GainError
from suspension_control.registry import controller_names
from suspension_msgs_py.config import ConfigError
from suspension_sim.app import cli
from suspension_sim.evaluation.corners import corner_context
from suspension_sim.evaluation.model_run import (command_column, ModelMember, run_model,
                                                 run_model_batch)
from suspension_sim.evaluation.model_scores import model_scores, score_units
from suspension_sim.evaluation.scores import full_score_result
from suspension_sim.evaluation.simulate import run
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.half_car_params import load_half_car
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.params import load_plant
from suspension_sim.roads import ZeroRoad
from suspension_sim.scenario import load_scenario, scenario_path

MODEL = HalfCarModel
#: The laws every corner runs in these tests; passive is the reference.
LAWS = ('passive', 'skyhook', 'tdc', 'tdannc')


@pytest.fixture(scope='module')
def params():
    return load_half_car()


@pytest.fixture(scope='module')
def bump():
    return load_scenario('bump')


@pytest.fixture(scope='module')
def bump_runs(bump):
    return {law: run_model(MODEL, bump, law) for law in LAWS}


def lag_of(later, earlier, largest):
    """Return the shift (samples, 0..largest) that best lines ``later`` up with ``earlier``."""
    scores = [float(np.dot(later[shift:], earlier[:earlier.size - shift]))
              for shift in range(largest + 1)]
    return int(np.argmax(scores))


def test_the_rear_wheel_meets_the_bump_a_wheelbase_after_the_front(bump_runs, bump, params):
    record = bump_runs['passive']
    step = params.step
    delay = params.wheelbase / bump.vehicle_speed
    assert record.meta['track_delays'] == [0.0, delay]
    expected = delay / step                     # 280 samples at 10 m/s
    front_road = np.flatnonzero(record['front_road_height'] > 0.0)
    rear_road = np.flatnonzero(record['rear_road_height'] > 0.0)
    assert rear_road[0] - front_road[0] == pytest.approx(expected, abs=1.0)
    # The rear road is the front road, later: the same heights, shifted.
    shift = int(round(expected))
    assert_allclose(record['rear_road_height'][shift:], record['front_road_height'][:-shift],
                    atol=1e-12)
    # The responses: the rear wheel and tire follow the front's a wheelbase later (the body
    # couples the corners, so not exactly: within 2 % of the delay). The deflection's tail
    # is the body's (coupled) motion: only its peak, the wheel's, lines up.
    for name in ('wheel_position', 'tire_load', 'deflection'):
        front, rear = record[f'front_{name}'], record[f'rear_{name}']
        peak_lag = int(np.argmax(np.abs(rear))) - int(np.argmax(np.abs(front)))
        assert abs(peak_lag - expected) <= 0.02 * expected, name
        if name != 'deflection':
            assert abs(lag_of(rear, front, 2 * shift) - expected) <= 0.02 * expected, name
    # Before the rear wheel reaches the bump its tire load is the body's doing: small.
    before = record.t < delay - 0.01
    assert np.abs(record['rear_tire_load'][before]).max() < \
        0.1 * np.abs(record['front_tire_load']).max()


@pytest.mark.parametrize('law', LAWS + ('lqr', 'mpc'))
def test_at_rest_on_a_flat_road_the_half_car_stays_at_rest(bump, law):
    flat = replace(bump, road=ZeroRoad(), road_spec={'kind': 'zero'}, speed=10.0,
                   duration=0.5)
    record = run_model(MODEL, flat, law)
    for name, values in record.channels.items():
        if name != 'sprung_mass':
            assert np.all(values == 0.0), name


def test_each_corner_s_law_improves_heave_comfort_over_passive_on_the_bump(bump_runs, params):
    scores = {law: model_scores(record, MODEL, params) for law, record in bump_runs.items()}
    passive = scores['passive']
    for law in LAWS[1:]:
        for name in ('heave_acceleration_wk_rms', 'heave_acceleration_rms',
                     'pitch_acceleration_wk_rms'):
            assert scores[law][name] < passive[name], (law, name)
        # Every corner worked: each actuator pushed.
        assert scores[law]['front_force_rms'] > 0.0 and scores[law]['rear_force_rms'] > 0.0
    assert passive['front_force_rms'] == 0.0 == passive['rear_force_rms']


@pytest.mark.parametrize('law', controller_names())
def test_every_registered_law_runs_on_each_corner(bump, law):
    start = replace(bump, duration=0.4)
    record = run_model(MODEL, start, law)
    assert all(np.isfinite(values).all() for values in record.channels.values())
    assert record.counts['controller_faults'] == 0
    if law != 'passive':
        assert np.abs(record['force_front']).max() > 0.0
        assert np.abs(record['force_rear']).max() > 0.0


def test_the_force_computed_at_a_sample_is_held_over_the_next_step(bump_runs):
    record = bump_runs['tdannc']
    for actuator, corner in zip(MODEL.ACTUATORS, ('front', 'rear')):
        assert_allclose(record[actuator][:-1], record[f'{corner}_applied_force'][1:],
                        rtol=0, atol=0)
        assert np.abs(record[actuator]).max() > 10.0
        assert np.array_equal(record[actuator], record[command_column(actuator)])  # no clip


def test_each_corner_saturates_at_its_own_limit(bump, params):
    limit = 50.0
    weak_front = replace(params, front=replace(params.front, actuator_force_limit=limit))
    record = run_model(MODEL, bump, 'tdc', params=weak_front)
    assert np.abs(record['force_front']).max() == limit
    assert np.abs(record['command_front']).max() > limit
    assert record.counts['force_front_saturated_steps'] > 0
    assert record.counts['force_rear_saturated_steps'] == 0
    assert np.abs(record['force_rear']).max() > limit
    assert record.counts['saturated_steps'] == record.counts['force_front_saturated_steps']


def test_each_corner_is_a_quarter_car_with_its_lever_rule_share(params):
    front, rear = (corner_context(c, params) for c in MODEL.corners(params))
    assert front.mass_nominal + rear.mass_nominal == pytest.approx(params.sprung_mass)
    assert front.mass_nominal / rear.mass_nominal == pytest.approx(
        params.cg_to_rear / params.cg_to_front)
    assert front.mass_max == pytest.approx(params.sprung_mass_max * params.cg_to_rear
                                           / params.wheelbase)
    assert (front.unsprung_mass, rear.spring, front.force_limit) == (
        params.front.unsprung_mass, params.rear.spring_linear,
        params.front.actuator_force_limit)
    statics = MODEL.static_tire_loads(params, params.sprung_mass)
    for context, static in zip((front, rear), statics):
        assert (context.mass_nominal + context.unsprung_mass) * params.gravity == \
            pytest.approx(static)


def members(params):
    """Three half cars differing in geometry (so in the rear delay), springs and damping."""
    return [ModelMember(params, 'ramp', {'c_sky': 1500.0}),
            ModelMember(replace(params, cg_to_front=1.1, cg_to_rear=1.6,
                                front=replace(params.front, spring_linear=21000.0)),
                        'heavy'),
            ModelMember(replace(params, pitch_inertia=1400.0,
                                rear=replace(params.rear, damping_compression=600.0,
                                             spring_cubic=1.0e6)),
                        None, [{'c_sky': 2500.0}, {'c_sky': 1000.0}])]


@pytest.mark.parametrize('law', ('skyhook', 'tdannc'))
def test_a_batch_of_half_cars_equals_each_member_run_alone(bump, params, law):
    group = members(params)
    if law != 'skyhook':
        group = [replace(m, gains=None) for m in group]
    batch = run_model_batch(MODEL, bump, law, group)
    together = batch.records()
    assert len(together) == len(group)
    alone = [run_model(MODEL, bump, law, m.gains, m.params, m.mass) for m in group]
    delays = {record.meta['track_delays'][1] for record in together}
    assert len(delays) == 2                          # the second member's wheelbase differs
    for a, b in zip(together, alone):
        assert a.meta == b.meta and a.mass == b.mass
        assert set(a.channels) == set(b.channels)
        for name in a.channels:
            assert_allclose(a[name], b[name], rtol=1e-9, atol=1e-12, err_msg=name)
        assert a.counts == b.counts
    # The members differ: a batch of one member repeated would pass the above.
    spread = np.ptp(batch.columns['heave_acceleration'], axis=0).max()
    assert spread > 0.1 * np.abs(batch.columns['heave_acceleration']).max()


@pytest.mark.parametrize('law', ('passive', 'tdannc', 'lqr'))
def test_the_quarter_car_through_the_model_runner_is_simulate_bit_for_bit(law):
    mine = run_model(QuarterCarModel, 'bump', law)
    reference = run('bump', law)
    for name in QuarterCarModel.CHANNELS + ('command', 'force'):
        assert np.array_equal(mine[name], reference[name]), name
    # ... and so are its scores, by the same score functions.
    plant = load_plant()
    scores = model_scores(mine, QuarterCarModel, plant)
    full = full_score_result(reference, plant)
    pairs = {'body_acceleration_rms': 'acc_rms', 'body_acceleration_wk_rms': 'acc_wk_rms',
             'corner_travel_max': 'defl_max', 'corner_fdyn_rms': 'fdyn_rms',
             'corner_fdyn_max': 'fdyn_max', 'corner_force_rms': 'force_rms',
             'corner_power_rms': 'power_rms', 'corner_energy': 'energy'}
    for ours, theirs in pairs.items():
        assert scores[ours] == full[theirs], ours
    assert scores['corner_fdyn_rms_ratio'] == full['fdyn_rms'] / full['static_wheel_load']


def test_the_scores_name_every_corner_and_use_the_static_tire_loads(bump_runs, params):
    scores = model_scores(bump_runs['skyhook'], MODEL, params)
    assert list(scores) == list(score_units(MODEL, params))
    statics = MODEL.static_tire_loads(params, params.sprung_mass)
    for corner, static in zip(('front', 'rear'), statics):
        assert scores[f'{corner}_fdyn_rms_ratio'] == pytest.approx(
            scores[f'{corner}_fdyn_rms'] / static, rel=1e-12)
        assert scores[f'{corner}_fdyn_max_ratio'] == pytest.approx(
            scores[f'{corner}_fdyn_max'] / static, rel=1e-12)
        assert scores[f'{corner}_travel_margin'] == pytest.approx(
            getattr(params, corner).travel_limit - scores[f'{corner}_travel_max'])


def test_bad_input_is_refused_with_a_clear_error(bump, params):
    with pytest.raises(ConfigError, match="unknown vehicle model 'full_car'"):
        run_model('full_car', bump)
    with pytest.raises(GainError, match="unknown controller 'nope'"):
        run_model(MODEL, bump, 'nope')
    with pytest.raises(GainError, match='tdc cannot run on the front corner: mass_estimate'):
        run_model(MODEL, bump, 'tdc', {'mass_estimate': 2 * params.sprung_mass})
    with pytest.raises(ValueError, match='3 gain sets for 2 corners'):
        run_model(MODEL, bump, 'skyhook', [{}, {}, {}])
    no_speed = replace(bump, road_spec={'kind': 'sine'}, speed=None)
    with pytest.raises(ValueError, match='gives no vehicle speed'):
        run_model(MODEL, no_speed)
    with pytest.raises(ValueError, match='speed must be positive'):
        run_model(MODEL, bump, speed=-1.0)
    with pytest.raises(ConfigError, match="unknown mass schedule 'huge' of the half car"):
        run_model(MODEL, bump, mass='huge')
    with pytest.raises(ValueError, match='same step and substeps'):
        run_model_batch(MODEL, bump, 'passive',
                        [ModelMember(params), ModelMember(replace(params, substeps=2))])
    with pytest.raises(ValueError, match='at least one member'):
        run_model_batch(MODEL, bump, 'passive', [])


def test_a_scenario_speed_that_contradicts_its_road_is_refused(tmp_path):
    path = tmp_path / 'bump.yaml'
    path.write_text(scenario_path('bump').read_text() + 'speed: 12.0\n')
    with pytest.raises(ConfigError, match="bump.yaml: speed: differs from the road's speed"):
        load_scenario(str(path))
    assert load_scenario('sine').vehicle_speed > 0.0


def test_the_command_line_runs_the_half_car_per_corner(capsys, bump, params):
    assert cli.main(['simulate', '--model', 'half_car', '--scenario', 'bump',
                     '--controller', 'skyhook', '--json']) == 0
    printed = json.loads(capsys.readouterr().out)
    expected = model_scores(run_model(MODEL, bump, 'skyhook'), MODEL, params)
    assert printed['scores'] == pytest.approx(expected, rel=1e-12)
    assert printed['model'] == 'half_car' and printed['corners'] == ['front', 'rear']
    assert cli.main(['simulate', '--model', 'half_car', '--controller', 'passive']) == 0
    table = capsys.readouterr().out
    assert all(name in table for name in expected)


@pytest.mark.parametrize('argv, message', [
    (['--model', 'full_car'], "unknown vehicle model 'full_car' (known: quarter_car, half_car)"),
    (['--model', 'half_car', '--controller', 'nope'], "unknown controller 'nope'"),
    (['--model', 'half_car', '--controller', 'tdc', '--set', 'mass_estimate=5000'],
     'tdc cannot run on the front corner'),
    (['--model', 'half_car', '--sensors', 'realistic'],
     '--model half_car: --sensors only run on the quarter car'),
    (['--model', 'half_car', '--mass', 'huge'], "unknown mass schedule 'huge'"),
])
def test_the_command_line_refuses_what_the_half_car_cannot_run(capsys, argv, message):
    assert cli.main(['simulate', *argv]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert message in err and 'Traceback' not in err
