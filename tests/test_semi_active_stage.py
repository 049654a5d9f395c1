"""The report's semi-active section: every law on the active car and on both damper layouts."""

from dataclasses import replace
import json

from suspension_sim.app.cli import main
from suspension_sim.app.semi_active_stage import CARS, semi_active_stage
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.scores import score_result
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import config_dir, load_plant


def test_the_replacing_damper_file_is_plant_yaml_without_its_damper():
    plant = load_plant(config_dir() / 'plant_semi_active_replacing.yaml')
    assert plant.actuator_kind == 'semi_active'
    assert plant.damping_extension == plant.damping_compression == 0.0
    assert plant.damper_damping_min > 0.0
    nominal = load_plant()
    assert replace(plant, actuator_kind='active', damping_extension=nominal.damping_extension,
                   damping_compression=nominal.damping_compression,
                   damper_damping_min=nominal.damper_damping_min,
                   damper_damping_max=nominal.damper_damping_max) == nominal


def test_each_cell_is_the_simulate_run_of_that_law_on_that_car(tmp_path):
    gains = {'skyhook': {'c_sky': 1500.0}}
    stage = semi_active_stage(['passive', 'skyhook'], gains, tmp_path, roads=['bump'])
    for car, name in CARS.items():
        plant = load_plant(config_dir() / name)
        for law in ('passive', 'skyhook'):
            record = run('bump', law, gains.get(law), plant=plant)
            expected = score_result(record)
            got = stage.results['bump'][law][car]
            assert got['acc_rms'] == expected['acc_rms'], (car, law)
            assert got['defl_max'] == expected['defl_max'], (car, law)
            assert got['clipped_share'] == record.counts['clipped_steps'] / len(record.t)
    # The damper beside the passive one: passive is the same car; a force actuator never clips.
    assert stage.results['bump']['passive']['beside']['acc_rms'] == \
        stage.results['bump']['passive']['active']['acc_rms']
    assert stage.results['bump']['skyhook']['active']['clipped_share'] == 0.0
    assert stage.results['bump']['skyhook']['beside']['clipped_share'] > 0.0
    saved = json.loads((tmp_path / 'semi_active.json').read_text())
    assert saved['results'] == stage.results and saved['gains'] == gains
    doc = Document()
    stage.section(doc)
    text = doc.markdown()
    assert (tmp_path / 'semi_active.md').read_text() == text
    assert 'what each law loses' in text and '| skyhook |' in text
    assert f"{stage.results['bump']['skyhook']['replacing']['acc_rms']:.3f}" in text


def test_a_law_a_car_refuses_is_shown_refused_not_dropped(monkeypatch):
    from suspension_control.base import GainError
    from suspension_sim.app import semi_active_stage as module

    def refusing(road, law, gains, plant):
        if plant.actuator_kind == 'semi_active':
            raise GainError('lqr: no design for this car')
        return run(road, law, gains, plant=plant)

    monkeypatch.setattr(module, 'simulate', refusing)
    stage = semi_active_stage(['lqr'], {}, roads=['bump'])
    assert stage.results['bump']['lqr']['beside'] == {'refused': 'lqr: no design for this car'}
    doc = Document()
    stage.section(doc)
    assert '| lqr |' in doc.markdown() and 'refused' in doc.markdown()


def test_the_command_writes_the_section_and_refuses_an_unknown_law(tmp_path, capsys):
    out = tmp_path / 'semi'
    assert main(['semi-active', '--out', str(out), '--quick', '--controller', 'skyhook']) == 0
    assert '| skyhook |' in (out / 'semi_active.md').read_text()
    assert json.loads((out / 'semi_active.json').read_text())['laws'] == ['skyhook']
    assert main(['semi-active', '--out', str(out), '--controller', 'nope']) == 2
    assert 'unknown controller nope' in capsys.readouterr().err
