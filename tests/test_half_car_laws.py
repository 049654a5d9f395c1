"""The vehicle laws on the half car: multi-input LQR and MPC, the wheelbase preview."""

from dataclasses import replace
import json

import numpy as np
from numpy.testing import assert_allclose
import pytest
from suspension_control.base import GainError
from suspension_control.vehicle import checked_stable
from suspension_control.vehicle_lqr import VehicleLQRController
from suspension_control.vehicle_mpc import VehicleMpcMember, VehicleMPCPreviewController
from suspension_control.vehicle_registry import load_vehicle_gains
from suspension_sim.app import cli
from suspension_sim.evaluation.model_run import ModelMember, run_model, run_model_batch
from suspension_sim.evaluation.model_scores import model_scores
from suspension_sim.evaluation.simulate import run
from suspension_sim.evaluation.vehicle_laws import vehicle_context
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.half_car_linear import linear_half_car
from suspension_sim.models.half_car_params import load_half_car
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.params import load_plant
from suspension_sim.roads import ZeroRoad
from suspension_sim.scenario import load_scenario

MODEL = HalfCarModel


@pytest.fixture(scope='module')
def params():
    return load_half_car()


@pytest.fixture(scope='module')
def bump():
    return load_scenario('bump')


@pytest.fixture(scope='module')
def runs(params, bump):
    """Return the bump's runs of the laws compared here, and their scores."""
    laws = {'passive': ('passive', None), 'lqr': ('vehicle_lqr', None),
            'mpc': ('vehicle_mpc', None),
            'wheelbase': ('vehicle_mpc_preview', {'preview_time': 0.0})}
    records = {key: run_model(MODEL, bump, law, gains=gains, params=params)
               for key, (law, gains) in laws.items()}
    return {key: (record, model_scores(record, MODEL, params))
            for key, record in records.items()}


def textbook_matrices(p, mass):
    """Return the linear half car of docs/half-car.md, written again here entry by entry."""
    a, b = p.cg_to_front, p.cg_to_rear
    inertia = p.pitch_inertia * mass / p.sprung_mass
    f, r = p.front, p.rear
    cf = 0.5 * (f.damping_extension + f.damping_compression)
    cr = 0.5 * (r.damping_extension + r.damping_compression)
    kf, kr, mf, mr = f.spring_linear, r.spring_linear, f.unsprung_mass, r.unsprung_mass
    # x = (d_f, d_r, z', theta', e_f, e_r, z_wf', z_wr'); S_f = kf d_f + cf (z' - a th' - vf)
    sf = np.array([kf, 0, cf, -a * cf, 0, 0, -cf, 0])
    sr = np.array([0, kr, cr, b * cr, 0, 0, 0, -cr])
    big_a = np.array([
        [0, 0, 1, -a, 0, 0, -1, 0],
        [0, 0, 1, b, 0, 0, 0, -1],
        -(sf + sr) / mass,
        (a * sf - b * sr) / inertia,
        [0, 0, 0, 0, 0, 0, 1, 0],
        [0, 0, 0, 0, 0, 0, 0, 1],
        (sf - np.array([0, 0, 0, 0, f.tire_stiffness, 0, f.tire_damping, 0])) / mf,
        (sr - np.array([0, 0, 0, 0, 0, r.tire_stiffness, 0, r.tire_damping])) / mr,
    ], dtype=float)
    big_b = np.array([[0, 0], [0, 0], [1 / mass, 1 / mass], [-a / inertia, b / inertia],
                      [0, 0], [0, 0], [-1 / mf, 0], [0, -1 / mr]])
    big_e = np.array([[0, 0], [0, 0], [0, 0], [0, 0], [-1, 0], [0, -1],
                      [f.tire_damping / mf, 0], [0, r.tire_damping / mr]])
    return big_a, big_b, big_e


def textbook_cost(big_a, big_b, w):
    """Return Q, R, N of the documented cost: comfort rows of A and B, travels, tires."""
    c, d = big_a[2:4], big_b[2:4]
    weight = np.diag([w['weight_heave'], w['weight_pitch']])
    select = np.zeros((2, 8))
    select[0, 0] = select[1, 1] = 1.0
    tire = np.zeros((2, 8))
    tire[0, 4] = tire[1, 5] = 1.0
    q = c.T @ weight @ c + w['weight_travel'] * select.T @ select \
        + w['weight_tire'] * tire.T @ tire
    return 0.5 * (q + q.T), w['weight_force'] * np.eye(2) + d.T @ weight @ d, c.T @ weight @ d


def test_the_linear_model_is_the_half_cars_equations(params):
    """At random states, forces and roads, A x + B u + E w is the model's own derivative."""
    p = replace(params, front=replace(params.front, tire_damping=150.0),
                rear=replace(params.rear, tire_damping=80.0))
    m = linear_half_car(p, 780.0)
    rng = np.random.default_rng(3)
    a_cg, b_cg = p.cg_to_front, p.cg_to_rear
    for _ in range(5):
        x = rng.normal(size=8) * [0.02, 0.1, 0.01, 0.1, 0.01, 0.5, 0.01, 0.5]
        u = rng.normal(size=2) * 500.0
        road = rng.normal(size=(2, 2)) * [0.01, 0.3]
        rate = MODEL.dynamics(tuple(x), tuple(u), tuple(map(tuple, road)), p, 780.0)
        z, v, th, om, wf, vf, wr, vr = x
        standard = np.array([z - a_cg * th - wf, z + b_cg * th - wr, v, om, wf - road[0, 0],
                             wr - road[1, 0], vf, vr])
        expected = np.array([v - a_cg * om - vf, v + b_cg * om - vr, rate[1], rate[3],
                             vf - road[0, 1], vr - road[1, 1], rate[5], rate[7]])
        got = m['a'] @ standard + m['b'] @ u + m['e'] @ road[:, 1]
        assert_allclose(got, expected, rtol=1e-12, atol=1e-9)
        assert_allclose(m['comfort_c'] @ standard + m['comfort_d'] @ u, [rate[1], rate[3]],
                        rtol=1e-12, atol=1e-9)


def test_the_gain_is_python_controls_on_the_documented_matrices(params):
    import control

    context = vehicle_context(MODEL, params, (0.0, 0.28))
    defaults = load_vehicle_gains('vehicle_lqr')
    for weights in (defaults, {**defaults, 'weight_pitch': 5.0, 'weight_tire': 1e5}):
        law = VehicleLQRController()
        law.configure(weights, context)
        big_a, big_b, _ = textbook_matrices(params, params.sprung_mass)
        expected, _, _ = control.lqr(big_a, big_b, *textbook_cost(big_a, big_b, weights),
                                     method='scipy')
        assert_allclose(np.array(law.gain), expected, rtol=1e-8, atol=1e-9)


def test_the_closed_loop_is_stable_at_the_nominal_and_extreme_masses(params):
    import control

    big_a, big_b, _ = textbook_matrices(params, params.sprung_mass)
    weights = load_vehicle_gains('vehicle_lqr')
    gain, _, _ = control.lqr(big_a, big_b, *textbook_cost(big_a, big_b, weights), method='scipy')
    for mass in (params.sprung_mass, params.sprung_mass_min, params.sprung_mass_max):
        a_m, b_m, _ = textbook_matrices(params, mass)
        assert np.max(np.linalg.eigvals(a_m - b_m @ gain).real) < 0.0, mass
    context = vehicle_context(MODEL, params, (0.0, 0.28))
    with pytest.raises(GainError, match='unstable at the sprung mass 690 kg'):
        checked_stable(-gain * 10.0, context, 'vehicle_lqr')


def test_the_lqr_beats_passive_on_heave_and_pitch_with_less_rms_travel(runs):
    """
    On the bump, lower heave and pitch (rms and Wk) and lower rms travel at each corner.

    The travel's peak is not lower (docs/half-car.md, "Vehicle laws", measures it).
    """
    passive, lqr = runs['passive'][1], runs['lqr'][1]
    for score in ('heave_acceleration_rms', 'heave_acceleration_wk_rms',
                  'pitch_acceleration_rms', 'pitch_acceleration_wk_rms',
                  'front_travel_rms', 'rear_travel_rms'):
        assert lqr[score] < passive[score], score
    assert runs['lqr'][0].counts['controller_faults'] == 0


def test_the_mpc_never_commands_beyond_the_force_limit(params, bump):
    limit = 250.0
    tight = replace(params, front=replace(params.front, actuator_force_limit=limit),
                    rear=replace(params.rear, actuator_force_limit=limit))
    for law in ('vehicle_mpc', 'vehicle_mpc_preview'):
        record = run_model(MODEL, bump, law, params=tight)
        commands = np.concatenate([record['command_front'], record['command_rear']])
        assert np.max(np.abs(commands)) <= limit
        assert np.max(np.abs(commands)) == pytest.approx(limit)   # the limit is reached
        assert record.counts['saturated_steps'] == 0


def test_the_wheelbase_preview_improves_the_rear_corner(runs):
    """The rear road from the front wheel's, with no look-ahead sensor, against no preview."""
    mpc, wheelbase = runs['mpc'][1], runs['wheelbase'][1]
    for score in ('rear_travel_rms', 'rear_travel_max', 'rear_fdyn_rms'):
        assert wheelbase[score] < mpc[score], score
    # Not the peak tire load: 1 % higher (docs/half-car.md, "Vehicle laws").
    rear_comfort = [float(np.sqrt(np.mean(runs[key][0]['rear_body_acceleration'] ** 2)))
                    for key in ('mpc', 'wheelbase')]
    assert rear_comfort[1] < rear_comfort[0]
    assert wheelbase['heave_acceleration_rms'] < mpc['heave_acceleration_rms']
    # The front corner sees no preview in either: its travel is the plain MPC's (within 1 %).
    assert wheelbase['front_travel_max'] == pytest.approx(mpc['front_travel_max'], rel=0.01)


def test_a_batch_equals_its_members_runs(params, bump):
    longer = replace(params, cg_to_rear=1.7)
    members = [ModelMember(params), ModelMember(longer, mass='heavy')]
    for law, gains in (('vehicle_lqr', None), ('vehicle_mpc_preview', {'horizon': 10})):
        members = [replace(m, gains=gains) for m in members]
        batch = run_model_batch(MODEL, bump, law, members).records()
        for member, record in zip(members, batch):
            single = run_model(MODEL, bump, law, gains=gains, params=member.params,
                               mass=member.mass)
            for name in ('force_front', 'force_rear', 'heave_acceleration'):
                assert_allclose(record[name], single[name], rtol=0, atol=1e-9)


def test_bad_uses_are_refused(params, bump):
    with pytest.raises(GainError, match='weight_heve: unknown gain'):
        run_model(MODEL, bump, 'vehicle_lqr', gains={'weight_heve': 1.0})
    with pytest.raises(ValueError, match='its gains are one mapping'):
        run_model(MODEL, bump, 'vehicle_lqr', gains=[{}, {}])
    with pytest.raises(ValueError, match='quarter_car has no linear model'):
        run_model(QuarterCarModel, bump, 'vehicle_lqr')


def test_the_per_corner_lqr_is_the_quarter_car_lqr_of_its_corner(params, bump):
    """
    The finding on the LQR per corner (docs/half-car.md): not a mapping error.

    With the pitch inertia ``m a b`` the corners decouple exactly; the front corner under the
    quarter-car LQR then moves as the quarter car of the corner's values under the same law,
    and the LQR's own cost is lower than passive's while its acceleration is higher.
    """
    decoupled = replace(params, pitch_inertia=params.sprung_mass * params.cg_to_front
                        * params.cg_to_rear)
    share = params.cg_to_rear / params.wheelbase
    c = params.front
    corner = replace(load_plant(), sprung_mass=share * params.sprung_mass,
                     sprung_mass_min=share * params.sprung_mass_min,
                     sprung_mass_max=share * params.sprung_mass_max,
                     unsprung_mass=c.unsprung_mass, spring_linear=c.spring_linear,
                     spring_cubic=0.0, damping_extension=c.damping_extension,
                     damping_compression=c.damping_compression,
                     tire_stiffness=c.tire_stiffness, tire_damping=c.tire_damping,
                     friction_suspension_force=0.0, friction_body_force=0.0,
                     actuator_force_limit=c.actuator_force_limit, travel_limit=c.travel_limit)
    weights = {'weight_acceleration': 1.0, 'weight_travel': 1e4, 'weight_tire': 1e5,
               'weight_force': 1e-7}   # controllers.yaml's lqr

    def cost(a, d, e, u):
        return float(np.sum(a ** 2 + 1e4 * d ** 2 + 1e5 * e ** 2 + 1e-7 * u ** 2))

    found = {}
    for law in ('passive', 'lqr'):
        half = run_model(MODEL, bump, law, params=decoupled, gains=weights if law == 'lqr'
                         else None)
        quarter = run(bump, law, plant=corner, gains=weights if law == 'lqr' else None)
        assert_allclose(half['front_body_acceleration'], quarter['body_acceleration'],
                        rtol=0, atol=1e-9)
        found[law] = (float(np.sqrt(np.mean(quarter['body_acceleration'] ** 2))),
                      cost(quarter['body_acceleration'], quarter['deflection'],
                           quarter['wheel_position'] - quarter['road_height'],
                           quarter['force']))
    assert found['lqr'][0] > found['passive'][0]      # worse comfort than passive ...
    assert found['lqr'][1] < found['passive'][1]      # ... for a lower cost of its weights


def test_the_command_line_runs_a_vehicle_law(capsys, runs):
    assert cli.main(['simulate', '--model', 'half_car', '--scenario', 'bump',
                     '--controller', 'vehicle_lqr', '--json']) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed['scores'] == pytest.approx(runs['lqr'][1], rel=1e-12)


@pytest.mark.parametrize('law', ('vehicle_lqr', 'vehicle_mpc', 'vehicle_mpc_preview'))
def test_at_rest_on_a_flat_road_a_vehicle_law_keeps_the_car_at_rest(bump, law):
    flat = replace(bump, road=ZeroRoad(), road_spec={'kind': 'zero'}, speed=10.0,
                   duration=0.3)
    record = run_model(MODEL, flat, law)
    for name, values in record.channels.items():
        if name != 'sprung_mass':
            assert np.all(values == 0.0), name


def test_the_rear_road_ahead_is_the_front_road_a_wheelbase_later(params, bump):
    """The wheelbase preview's road velocities are the rear track's, at each step ahead."""
    delay = params.wheelbase / bump.vehicle_speed
    context = vehicle_context(MODEL, params, (0.0, delay))
    gains = {**load_vehicle_gains('vehicle_mpc_preview'), 'preview_time': 0.0}
    member = VehicleMpcMember(VehicleMPCPreviewController.validate(gains, context), context,
                              True)
    period = 1.0 / gains['rate']
    for now in (0.05, 0.2, 0.31):      # the rear's road ahead: before, on and past the bump
        member.reset()
        steps = int(round(now / params.step))
        for k in range(steps + 1):
            member.record(k * params.step, bump.road(k * params.step)[0])
        w = member.road_velocities(now, bump.road(now)[0], None).reshape(-1, 2)
        starts = now + period * np.arange(gains['horizon']) - delay
        rear = [(bump.road(s + period)[0] - bump.road(s)[0]) / period for s in starts]
        assert np.all(w[:, 0] == 0.0)      # no look-ahead sensor: the front's unknown
        assert_allclose(w[:, 1], rear, rtol=0, atol=1e-9)
        assert np.any(w[:, 1] != 0.0) == any(r != 0.0 for r in rear)


def test_coordination_lowers_the_pitch_against_a_law_per_corner_of_the_same_cost(params, bump):
    """The corners' cost over the body: q_z 2 and q_p a^2 + b^2 (the sum of a_f^2, a_r^2)."""
    corner = {'weight_acceleration': 1.0, 'weight_travel': 1e3, 'weight_tire': 1e4,
              'weight_force': 1e-7}
    body = {'weight_heave': 2.0, 'weight_pitch': params.cg_to_front ** 2
            + params.cg_to_rear ** 2, 'weight_travel': 1e3, 'weight_tire': 1e4,
            'weight_force': 1e-7}
    per_corner = model_scores(run_model(MODEL, bump, 'lqr', gains=corner, params=params),
                              MODEL, params)
    coordinated = model_scores(run_model(MODEL, bump, 'vehicle_lqr', gains=body,
                                         params=params), MODEL, params)
    for score in ('pitch_acceleration_rms', 'pitch_acceleration_wk_rms'):
        assert coordinated[score] < per_corner[score], score
    # and the heave within 1 % of the per-corner law's: the corners are nearly decoupled
    assert coordinated['heave_acceleration_rms'] == pytest.approx(
        per_corner['heave_acceleration_rms'], rel=0.01)


def test_the_vehicle_laws_defaults_come_from_their_file_and_a_bad_one_names_it(tmp_path):
    from suspension_msgs_py.config import ConfigError, config_dir

    text = (config_dir() / 'vehicle_controllers.yaml').read_text()
    assert load_vehicle_gains('vehicle_mpc_preview')['wheelbase_preview'] is True
    changed = tmp_path / 'vehicle_controllers.yaml'
    changed.write_text(text.replace('weight_pitch: 1.0 ', 'weight_pitch: 3.0 ', 1))
    assert load_vehicle_gains('vehicle_lqr', changed)['weight_pitch'] == 3.0
    changed.write_text(text.replace('weight_force: 1.0e-7', 'weight_force: -1.0', 1))
    with pytest.raises(ConfigError, match='vehicle_controllers.yaml: vehicle_lqr.weight_force'):
        load_vehicle_gains('vehicle_lqr', changed)
