"""
``suspension study --model half_car``: the robustness atlas on the half car.

Checked: a tiny half-car study runs through the study's machinery (Dask, results.csv,
report), each of its rows is the half car's scores of that member run alone by
``run_model``, the report names the half car and its scores, the settings the half car
does not have are refused naming the file and the field, and a quarter-car study's
fingerprint does not see the new ``model`` field.
"""

from dataclasses import replace
import hashlib
import json

import pytest
from suspension_msgs_py.config import ConfigError, Fields
from suspension_sim.app.cli import main
from suspension_sim.app.study import (BASE_SCENARIO, read_rows, result_columns, RESULTS,
                                      study_gains)
from suspension_sim.app.study_analysis import answers, with_comfort
from suspension_sim.app.study_config import (fingerprint, load_study, parse_study,
                                             plan_study, STUDY_MODELS)
from suspension_sim.evaluation.model_run import run_model
from suspension_sim.evaluation.model_scores import model_scores, score_units
from suspension_sim.evaluation.model_study_runs import (feasible, model_member, ModelTask,
                                                        study_scenario)
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.registry import load_model_params
from suspension_sim.scenario import load_scenario
import yaml

MODEL = 'half_car'
#: Per-corner laws (one with an M_bar), a vehicle law and the passive reference.
LAWS = ['passive', 'skyhook', 'tdc', 'vehicle_lqr']


def half_car_settings():
    """Return study_half_car.yaml's content as a mapping."""
    with open(load_study(model=MODEL).source) as handle:
        return yaml.safe_load(handle)


@pytest.fixture(scope='module')
def study(tmp_path_factory):
    """Run a tiny half-car study by the CLI (``--model half_car``, one worker)."""
    folder = tmp_path_factory.mktemp('half_car_study')
    data = half_car_settings()
    data['quick'] = dict(data['quick'], controllers=LAWS, duration=0.3, replicates=2,
                         axes={'mass_estimate_ratio': [1.6], 'sprung_mass': [890.0],
                               'speed': [10.0]},
                         map={'x': 'road_class', 'x_values': ['B', 'C'], 'y': 'speed',
                              'y_values': [20.0]})
    data['timeout'] = 300.0
    path = folder / 'study.yaml'
    path.write_text(yaml.safe_dump(data))
    out = folder / 'out'
    assert main(['study', '--model', MODEL, '--quick', '--workers', '1', '--config',
                 str(path), '--out', str(out)]) == 0
    config = load_study(path, quick=True, model=MODEL)
    rows = read_rows(out / RESULTS, result_columns(config))
    return config, rows, out


def test_every_run_is_its_member_run_alone(study):
    config, rows, _ = study
    runs = plan_study(config)
    assert sorted(rows) == [run.index for run in runs]
    params = load_model_params(MODEL)
    base = load_scenario(BASE_SCENARIO)
    scores = list(score_units(HalfCarModel, params))
    gains = study_gains(config)
    speeds = set()
    for run in runs:
        task = ModelTask(run.controller, (run,), MODEL, params, base, config.duration,
                         config.seed, gains[run.controller])
        member, road_seed = model_member(task, dict(run.settings), run.replicate)
        scenario = replace(study_scenario(task), road=member.road)
        alone = model_scores(run_model(HalfCarModel, scenario, run.controller, member.gains,
                                       params, member.mass, member.speed), HalfCarModel, params)
        row = rows[run.index]
        assert (row['controller'], row['road_seed']) == (run.controller, road_seed)
        assert {a: row[a] for a in config.axis_names} == dict(run.settings)
        for name in scores:
            assert row[name] == pytest.approx(alone[name], rel=1e-9, abs=1e-12), name
        assert row['feasible'] == int(feasible(alone, ('front', 'rear')))
        speeds.add(member.speed)
    assert len(speeds) > 1              # the speed axis moved the rear track's delay
    # The laws differ: a study of passive runs only would pass the above.
    nominal = [r for r in rows.values() if r['condition'] == 0 and r['replicate'] == 0]
    assert len({r['heave_acceleration_wk_rms'] for r in nominal}) == len(LAWS)
    # The M_bar axis moves TDC (each corner's M_bar) and leaves skyhook's gains alone.
    ratio = {r['condition'] for r in rows.values() if r['mass_estimate_ratio'] == 1.6}
    for law, moved in (('tdc', True), ('skyhook', False)):
        off = [r['heave_acceleration_wk_rms'] for r in rows.values()
               if r['controller'] == law and r['condition'] in ratio]
        at = [r['heave_acceleration_wk_rms'] for r in nominal_runs(rows, law)]
        assert (off != at) is moved, law


def nominal_runs(rows, law):
    """Return ``law``'s rows at the nominal point (condition 0), by replicate."""
    return sorted((r for r in rows.values() if r['controller'] == law and r['condition'] == 0),
                  key=lambda r: r['replicate'])


def test_the_report_names_the_half_car_and_its_scores(study):
    config, rows, out = study
    text = (out / 'study.md').read_text()
    assert 'the half car (config/half_car.yaml' in text
    assert 'heave_acceleration_wk_rms over passive, half_car' in text
    for _, title, _ in STUDY_MODELS[MODEL].nominal_scores:
        assert title in text, title
    assert f'controllers ({", ".join(LAWS)})' in text
    # The answers are the paired verdicts of the rows, one per condition, in the report.
    found = answers(with_comfort(list(rows.values()), STUDY_MODELS[MODEL].comfort), config)
    assert len(found) == len({r['condition'] for r in rows.values()}) > 1
    for answer in found:
        assert f'| {answer.label} | {answer.winner or "none"} |' in text, answer.label
    assert any(answer.winner for answer in found)
    assert (out / 'study_road_holding.png').is_file()


def test_settings_the_half_car_lacks_are_refused(capsys, tmp_path):
    data = half_car_settings()
    bad = [(dict(data, model='tricycle'), r'model: .*tricycle'),
           (dict(data, axes=dict(data['axes'], parameter_spread=[0.1])),
            r'axes.parameter_spread: the half_car has no parameter_spread axis'),
           (dict(data, nominal=dict(data['nominal'], actuator_delay=0.0)),
            r'nominal.actuator_delay: the half_car has no actuator_delay axis'),
           (dict(data, map=dict(data['map'], y='accel_noise_density')),
            r'map.y: the half_car has no accel_noise_density axis'),
           (dict(data, shared=['tdc']), r'shared: the half_car has no shared settings'),
           (dict(data, shared_from='tdannc'), r'shared_from: the half_car has no shared'),
           (dict(data, axes=dict(data['axes'], sprung_mass=[94.38])),
            r'axes.sprung_mass: sprung_mass must lie in \[690, 890\]'),
           (dict(data, nominal=dict(data['nominal'], mass_estimate_ratio=2.0)),
            r'nominal.mass_estimate_ratio: .*\(M_bar < 2 m_c\)'),
           (dict(data, controllers=['passive', 'vehicle_nosuch']),
            r'controllers: expected a list of distinct names')]
    for changed, problem in bad:
        with pytest.raises(ConfigError, match=f'study_half_car.yaml: {problem}'):
            parse_study(Fields(changed, 'study_half_car.yaml'))
    # A vehicle law is the half car's only: the quarter car's study refuses it.
    quarter = yaml.safe_load(open(load_study().source))
    with pytest.raises(ConfigError, match='study.yaml: controllers: expected a list'):
        parse_study(Fields(dict(quarter, controllers=['passive', 'vehicle_lqr']),
                           'study.yaml'))
    # --model and the file must agree; an unknown --model is refused before any run.
    assert main(['study', '--model', MODEL, '--config', load_study().source,
                 '--out', str(tmp_path)]) == 2
    assert 'model: the file studies the quarter_car, not the half_car' in \
        capsys.readouterr().err
    assert main(['study', '--model', 'tricycle', '--out', str(tmp_path)]) == 2
    assert '--model tricycle' in capsys.readouterr().err
    assert main(['study', '--model', MODEL, '--gains', load_study().source,
                 '--out', str(tmp_path)]) == 2
    assert "tuned gains are the quarter car's" in capsys.readouterr().err


def test_a_quarter_car_study_keeps_its_fingerprint():
    config = load_study()
    assert config.model == 'quarter_car' and config.axis_names == tuple(config.nominal)
    # The digest of the fields a quarter-car study had before it had a model.
    fields = replace(config, batch_size=0, retries=0, timeout=0.0, relevant_change=0.0,
                     source='').__dict__
    before = {k: v for k, v in fields.items() if k != 'model'}
    text = json.dumps(before, sort_keys=True, default=list)
    assert fingerprint(config) == hashlib.sha256(text.encode()).hexdigest()[:16]
    half = load_study(model=MODEL)
    assert fingerprint(half) != fingerprint(replace(half, model='quarter_car'))
