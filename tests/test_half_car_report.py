"""The half car's report section: its files, tables, figures' data and verdicts, recomputed."""

import json

import numpy as np
import pytest
from suspension_sim.app import cli, half_car_stage as stage_module
from suspension_sim.app.half_car_report import (ACCELERATION_FIGURE, BUMP, cell,
                                                COMFORT_COLUMNS, CORNER_COLUMNS, mean_cell,
                                                RANDOM, TRAVEL_FIGURE)
from suspension_sim.app.half_car_stage import (half_car_stage, HalfCarPlan, QUICK_PLAN,
                                               scenario_for)
from suspension_sim.evaluation.model_run import run_model
from suspension_sim.evaluation.model_scores import model_scores
from suspension_sim.evaluation.paired_statistics import paired
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.models.half_car import HalfCarModel
from suspension_sim.models.half_car_params import load_half_car

#: What the issue asks the section to show, per road: comfort (heave and pitch, Wk and
#: unweighted), front and rear travel and tire load, and each corner's actuator effort.
ISSUE_SCORES = ('heave_acceleration_rms', 'heave_acceleration_wk_rms',
                'pitch_acceleration_rms', 'pitch_acceleration_wk_rms',
                'front_travel_max', 'rear_travel_max', 'front_fdyn_rms_ratio',
                'rear_fdyn_rms_ratio', 'front_force_rms', 'rear_force_rms')
ISSUE_LAWS = ('passive', 'skyhook', 'tdc', 'tdannc')


@pytest.fixture(scope='module')
def quick(tmp_path_factory):
    folder = tmp_path_factory.mktemp('half_car')
    return half_car_stage(folder, quick=True), folder


@pytest.fixture(scope='module')
def params():
    return load_half_car()


def tables(markdown: str, heading: str) -> list[dict[str, dict[str, str]]]:
    """Return the tables under ``heading`` (up to the next heading): law -> header -> cell."""
    text = markdown.split(heading, 1)[1].split('\n#', 1)[0]
    found = []
    for block in text.split('\n\n'):
        lines = [line for line in block.splitlines() if line.startswith('|')]
        if len(lines) < 3:
            continue
        split = [[c.strip() for c in line.strip('|').split('|')] for line in lines]
        found.append({row[0]: dict(zip(split[0], row)) for row in split[2:]})
    return found


def header(name: str) -> str:
    return COMFORT_COLUMNS.get(name) or CORNER_COLUMNS[name][0]


def cells(markdown: str, heading: str) -> dict[str, dict[str, str]]:
    """Return law -> header -> cell of the comfort and per-corner tables under ``heading``."""
    comfort, corners = tables(markdown, heading)[:2]
    return {law: {**comfort[law], **corners[law]} for law in comfort}


def test_the_quick_stage_writes_its_files(quick):
    stage, folder = quick
    for name in ('half_car.md', 'scores.json', ACCELERATION_FIGURE, TRAVEL_FIGURE):
        assert (folder / name).is_file(), name
    for figure in (ACCELERATION_FIGURE, TRAVEL_FIGURE):
        assert (folder / figure).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
        assert f'({figure})' in (folder / 'half_car.md').read_text()
    assert not stage.failed
    assert set(ISSUE_LAWS) <= set(stage.plan.laws)


@pytest.mark.parametrize('heading', ['## Bump', '## Random road'])
def test_every_score_of_the_issue_has_a_column_and_every_law_a_row(quick, heading):
    _, folder = quick
    found = cells((folder / 'half_car.md').read_text(), heading)
    assert sorted(found) == sorted(QUICK_PLAN.laws)
    for law in ISSUE_LAWS:
        for name in ISSUE_SCORES:
            assert found[law][header(name)] not in ('', '-', 'not scored'), (law, name)


def test_bump_numbers_are_run_models_scores(quick, params):
    _, folder = quick
    markdown = (folder / 'half_car.md').read_text()
    found = cells(markdown, '## Bump')
    saved = json.loads((folder / 'scores.json').read_text())
    scenario = scenario_for(BUMP, QUICK_PLAN.bump_duration)
    for law in ('passive', 'tdannc'):
        scores = model_scores(run_model(HalfCarModel, scenario, law, params=params),
                              HalfCarModel, params)
        assert saved['bump'][law] == scores
        for name in [*COMFORT_COLUMNS, *CORNER_COLUMNS]:
            assert found[law][header(name)] == cell(name, scores[name]), (law, name)


def test_random_road_numbers_and_verdicts_are_recomputed_over_the_seeds(quick, params):
    _, folder = quick
    markdown = (folder / 'half_car.md').read_text()
    found = cells(markdown, '## Random road')
    saved = json.loads((folder / 'scores.json').read_text())
    runs = {law: {seed: model_scores(run_model(
        HalfCarModel, scenario_for(RANDOM, QUICK_PLAN.random_duration, seed), law,
        params=params), HalfCarModel, params) for seed in QUICK_PLAN.seeds}
        for law in ('passive', 'skyhook')}
    # The seeds give different roads: a mean over one road repeated would be no sample.
    first, second = (runs['passive'][s]['heave_acceleration_rms'] for s in QUICK_PLAN.seeds)
    assert first != second
    for law, seeds in runs.items():
        assert saved['random'][law] == {str(s): v for s, v in seeds.items()}
        for name in [*COMFORT_COLUMNS, *CORNER_COLUMNS]:
            values = [v[name] for v in seeds.values()]
            assert found[law][header(name)] == mean_cell(name, values)
    difference = paired({s: v['heave_acceleration_wk_rms'] for s, v in runs['skyhook'].items()},
                        {s: v['heave_acceleration_wk_rms'] for s, v in runs['passive'].items()})
    verdict = saved['verdicts']['skyhook']['heave_acceleration_wk_rms']
    assert verdict['mean'] == difference.mean and verdict['n'] == len(QUICK_PLAN.seeds)
    assert verdict['p_holm'] >= verdict['p']
    base = np.mean([v['heave_acceleration_wk_rms'] for v in runs['passive'].values()])
    row = tables(markdown, '## Random road')[2]['skyhook']
    assert row['heave Wk vs passive'].startswith(f'{100.0 * difference.mean / base:+.1f} ± ')


def test_the_bump_figure_shows_the_front_hit_then_the_rear_the_wheelbase_later(quick, params):
    stage, _ = quick
    data = stage.figures[TRAVEL_FIGURE]
    assert stage.figures[ACCELERATION_FIGURE] is data
    speed = scenario_for(BUMP, None).vehicle_speed
    delay = params.wheelbase / speed
    assert data['rear_crest'] - data['front_crest'] == pytest.approx(delay, abs=params.step)
    record = stage.bump_records['passive']
    mask = record.window_mask()
    for law, series in data['series'].items():
        t = data['t']
        front = t[np.argmax(np.abs(series['front_deflection']))]
        rear = t[np.argmax(np.abs(series['rear_deflection']))]
        assert rear - front == pytest.approx(delay, rel=0.05), law
        assert front < data['rear_crest'] - 0.5 * delay
    np.testing.assert_array_equal(data['series']['passive']['pitch_acceleration'],
                                  record['pitch_acceleration'][mask])


def test_a_run_that_is_not_finite_is_reported_not_scored(tmp_path, monkeypatch, capsys):
    real = stage_module.run_model

    def diverging(model, scenario, law, **kwargs):
        record = real(model, scenario, law, **kwargs)
        if law == 'skyhook':
            record.channels['heave_acceleration'][-1] = np.nan
        return record

    monkeypatch.setattr(stage_module, 'run_model', diverging)
    plan = HalfCarPlan(('passive', 'skyhook'), (1,), bump_duration=0.5, random_duration=0.5)
    stage = half_car_stage(tmp_path, plan=plan)
    assert [f[:2] for f in stage.failed] == [('skyhook', BUMP), ('skyhook', f'{RANDOM} seed 1')]
    markdown = (tmp_path / 'half_car.md').read_text()
    assert cells(markdown, '## Bump')['skyhook'][header('heave_acceleration_rms')] == \
        'not scored'
    assert 'Not scored (left out of the tables): skyhook on bump (not finite: ' \
        'heave_acceleration)' in markdown
    with pytest.raises(ValueError, match='must start with passive'):
        half_car_stage(tmp_path, plan=HalfCarPlan(('skyhook',), (1,)))


def test_the_section_names_its_figures_under_the_experiments_folder(quick):
    stage, _ = quick
    doc = Document()
    stage.section(doc)
    images = [block[1] for block in doc.blocks if block[0] == 'image']
    assert images == [f'half_car/{ACCELERATION_FIGURE}', f'half_car/{TRAVEL_FIGURE}']
    assert ('heading', 2, 'The half car: heave and pitch, the front wheel then the rear') \
        in doc.blocks


def test_the_command_writes_the_quick_section(tmp_path):
    assert cli.main(['half-car', '--quick', '--out', str(tmp_path / 'out')]) == 0
    saved = json.loads((tmp_path / 'out' / 'scores.json').read_text())
    assert saved['laws'] == list(QUICK_PLAN.laws)
    assert (tmp_path / 'out' / 'half_car.md').is_file()
