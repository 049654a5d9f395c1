"""Bad configuration is refused at load with one line naming the file, field and value."""

import shutil
import subprocess
import sys

import pytest
from suspension_msgs_py.config import config_dir, ConfigError
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario
import yaml


@pytest.fixture
def config_copy(tmp_path):
    target = tmp_path / 'config'
    shutil.copytree(config_dir(), target)
    return target


def edit(path, change):
    data = yaml.safe_load(path.read_text())
    change(data)
    path.write_text(yaml.safe_dump(data))


def refused(loader, path, *words):
    with pytest.raises(ConfigError) as info:
        loader(path)
    message = str(info.value)
    assert '\n' not in message
    assert str(path) in message
    for word in words:
        assert word in message, message
    return message


PLANT_CASES = [
    ('missing field', lambda d: d.pop('unsprung_mass'), ['unsprung_mass', 'missing']),
    ('wrong type', lambda d: d.update(tire_stiffness='stiff'), ['tire_stiffness', "'stiff'"]),
    ('non-finite', lambda d: d.update(spring_linear=float('nan')), ['spring_linear', 'finite']),
    ('infinite', lambda d: d.update(tire_damping=float('inf')), ['tire_damping', 'finite']),
    ('negative mass', lambda d: d.update(unsprung_mass=-23.9), ['unsprung_mass', '-23.9']),
    ('negative stiffness', lambda d: d.update(spring_linear=-8400.0),
     ['spring_linear', 'positive']),
    ('zero step', lambda d: d.update(step=0.0), ['step', 'positive']),
    ('negative step', lambda d: d.update(step=-0.001), ['step', '-0.001']),
    ('mass outside bounds', lambda d: d.update(sprung_mass=200.0), ['sprung_mass', '200']),
    ('schedule outside bounds', lambda d: d['mass_schedules']['heavy'].update(mass=300.0),
     ['mass_schedules.heavy.mass', '300']),
    ('misspelt field', lambda d: d.update(tyre_stiffness=1.0), ['tyre_stiffness', 'unknown']),
    ('bad friction flag', lambda d: d['friction_body'].update(enabled='yes'),
     ['friction_body.enabled']),
    ('zero substeps', lambda d: d.update(substeps=0), ['substeps']),
]


@pytest.mark.parametrize('case, change, words', PLANT_CASES, ids=[c[0] for c in PLANT_CASES])
def test_bad_plant_values_are_refused(config_copy, case, change, words):
    path = config_copy / 'plant.yaml'
    edit(path, change)
    refused(load_plant, path, *words)


SCENARIO_CASES = [
    ('unknown road class', lambda d: d['road'].update({'class': 'Z'}), ['road.class', "'Z'"]),
    ('missing duration', lambda d: d.pop('duration'), ['duration', 'missing']),
    ('negative speed', lambda d: d['road'].update(speed=-20.0), ['road.speed', '-20']),
    ('window past the end', lambda d: d.update(score_window=[0.0, 50.0]), ['score_window']),
    ('unknown road kind', lambda d: d['road'].update(kind='cobbles'), ['road.kind', 'cobbles']),
]


@pytest.mark.parametrize('case, change, words', SCENARIO_CASES,
                         ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenario_values_are_refused(config_copy, case, change, words):
    path = config_copy / 'scenarios' / 'random_d.yaml'
    edit(path, change)
    refused(load_scenario, path, *words)


def test_unreadable_and_malformed_files(tmp_path):
    refused(load_plant, tmp_path / 'absent.yaml', 'cannot read')
    broken = tmp_path / 'plant.yaml'
    broken.write_text('sprung_mass: [1, 2\n')
    refused(load_plant, broken, 'YAML')
    broken.write_text('- a list\n')
    refused(load_plant, broken, 'mapping')


def test_yaml11_exponent_without_sign_is_read_as_a_number(config_copy):
    path = config_copy / 'plant.yaml'
    path.write_text(path.read_text().replace('spring_cubic: 1.0e6', 'spring_cubic: 2.0e6'))
    assert load_plant(path).spring_cubic == 2.0e6


def test_cli_reports_a_bad_config_in_one_line(config_copy):
    edit(config_copy / 'plant.yaml', lambda d: d.update(unsprung_mass=-1.0))
    proc = subprocess.run(
        [sys.executable, '-m', 'suspension_sim.app.cli', 'simulate', '--scenario', 'bump'],
        capture_output=True, text=True, env={'SUSPENSION_CONFIG_DIR': str(config_copy),
                                             'PATH': '/usr/bin:/bin'})
    assert proc.returncode == 2
    assert proc.stdout == ''
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'unsprung_mass' in lines[0] and 'Traceback' not in proc.stderr
