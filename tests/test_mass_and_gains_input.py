"""A constant sprung mass given in kg, and a gains file whose one section is misspelt."""

import pytest
from suspension_control.registry import load_gains
from suspension_msgs_py.config import ConfigError
from suspension_sim.params import load_plant


def test_a_mass_in_kg_within_the_bounds_of_plant_yaml_is_a_constant_schedule():
    plant = load_plant()
    for given in (120, '120', '154.3', plant.sprung_mass_min):
        schedule = plant.mass_schedule(given)
        assert schedule.kind == 'constant' and schedule.extremes == (float(given),) * 2
    assert plant.mass_schedule('heavy') is plant.mass_schedules['heavy']
    with pytest.raises(ConfigError, match=r'200 kg is outside the sprung-mass bounds of '
                                          r'plant.yaml \[94.38, 154.3\] kg'):
        plant.mass_schedule('200')
    with pytest.raises(ConfigError, match="unknown mass schedule 'huge'"):
        plant.mass_schedule('huge')


def test_simulate_and_graph_take_a_mass_in_kg(capfd):
    from suspension_sim.app.cli import main
    from suspension_sim.app.graph import plan_graph

    assert main(['simulate', '--scenario', 'bump', '--mass', '120']) == 0
    assert 'mass 120 kg' in capfd.readouterr().out
    assert plan_graph('bump', 'passive', mass='120').mass_text == '120 kg'
    assert main(['simulate', '--scenario', 'bump', '--mass', '20']) == 2
    assert 'outside the sprung-mass bounds' in capfd.readouterr().err


def test_a_gains_file_with_only_an_unknown_section_names_that_section(tmp_path):
    gains = tmp_path / 'gains.yaml'
    gains.write_text('tdcc:\n  lp: 5.0\n')
    with pytest.raises(ConfigError, match=r'gains.yaml: tdcc: unknown section \(controllers: '
                                          r'passive, .*; the file has no tdc section\)'):
        load_gains('tdc', gains)
    gains.write_text('loop:\n  divider: 1\n')
    with pytest.raises(ConfigError, match="tdc: missing section for controller 'tdc'"):
        load_gains('tdc', gains)
