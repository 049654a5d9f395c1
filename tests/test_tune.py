"""
``suspension tune`` (issue 15): PSO on batched runs beats the printed gains.

Every controller is tuned with the same small budget and seed on two short roads (a cut
bump and a cut random road) so that the test takes seconds; the objective is the default
one (weighted rms body acceleration with the eqs. 9-10 penalties).
"""

from dataclasses import replace
import math

import pytest
from suspension_control.registry import controller_names, load_gains
from suspension_msgs_py.config import ConfigError, Fields
from suspension_sim.app.cli import main
from suspension_sim.app.experiment import tuned_gains
from suspension_sim.app.tune import tune_controller, write_outputs
from suspension_sim.app.tune_config import load_tune, parse_tune
from suspension_sim.evaluation.objective import evaluate, objective, road_set
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario
import yaml

TUNED = [name for name in controller_names() if name != 'passive']


@pytest.fixture(scope='module')
def setting():
    plant = load_plant()
    bump = replace(load_scenario('bump'), score_end=0.6)
    rough = replace(load_scenario('random_d'), duration=0.6, score_end=0.6)
    config = replace(load_tune(), roads=('bump', 'random_d'), road_weights=(1.0, 1.0),
                     budget=24, population=8)
    return config, plant, road_set([bump, rough], config.road_weights, plant)


@pytest.fixture(scope='module')
def results(setting):
    config, plant, roads = setting
    return {name: tune_controller(name, config, plant=plant, roads=roads,
                                  show_progress=False) for name in TUNED}


@pytest.mark.parametrize('controller', TUNED)
def test_tuned_gains_beat_the_printed_ones(controller, results, setting):
    config, plant, roads = setting
    result = results[controller]
    assert result.evaluations == config.budget  # the same budget for every controller
    assert result.tuned_value < result.printed_value
    # The reported value is the objective of the written gains, evaluated afresh.
    again = objective(evaluate(controller, [result.gains], roads, plant), roads,
                      config.penalty, config.failure_value)[0]
    assert again == pytest.approx(result.tuned_value, rel=1e-12)
    printed = objective(evaluate(controller, [load_gains(controller)], roads, plant),
                        roads, config.penalty, config.failure_value)[0]
    assert printed == pytest.approx(result.printed_value, rel=1e-12)


def test_same_seed_same_gains(setting, results):
    config, plant, roads = setting
    again = tune_controller('skyhook', config, plant=plant, roads=roads, show_progress=False)
    assert again.gains == results['skyhook'].gains


def test_outputs_are_accepted_by_simulate(results, setting, tmp_path, capsys):
    config = setting[0]
    written = write_outputs(list(results.values()), config, tmp_path)
    assert {p.name for p in written} >= {'gains.yaml', 'convergence.png', 'tune.md',
                                         'tune.json'}
    document = yaml.safe_load((tmp_path / 'gains.yaml').read_text())
    assert set(document) == set(TUNED)
    gains_file = str(tmp_path / 'gains.yaml')
    assert main(['simulate', '--controller', 'tdc', '--gains', gains_file, '--json']) == 0
    only_tdc = tmp_path / 'tdc.yaml'
    only_tdc.write_text(yaml.safe_dump({'tdc': document['tdc']}))
    assert main(['simulate', '--controller', 'pid', '--gains', str(only_tdc)]) == 2
    assert 'pid: missing section' in capsys.readouterr().err


def test_pareto_front(setting):
    config, plant, roads = setting
    result = tune_controller('skyhook', config, pareto=True, plant=plant, roads=roads,
                             show_progress=False)
    assert result.front and all({'comfort', 'travel', 'tire', 'c_sky'} <= set(p)
                                for p in result.front)
    assert math.isfinite(result.tuned_value)


def test_bad_tune_settings_are_refused(tmp_path, capsys):
    data = yaml.safe_load(open(load_tune().source))
    data['space']['tdc'] = {'lp': [10.0, 1.0, 'log']}
    with pytest.raises(ConfigError, match='space.tdc.lp: low must be below high'):
        parse_tune(Fields(data, 'tune.yaml'))
    data['space']['tdc'] = {'gamma': [0.0, 1.0, 'linear']}
    with pytest.raises(ConfigError, match='not a numeric gain of tdc'):
        parse_tune(Fields(data, 'tune.yaml'))
    assert main(['tune', '--controller', 'tdc', '--roads', 'nowhere',
                 '--out', str(tmp_path)]) == 2
    assert 'unknown scenario' in capsys.readouterr().err
    assert main(['tune', '--controller', 'nope', '--out', str(tmp_path)]) == 2


def test_graph_and_experiment_take_a_gains_file(tmp_path, monkeypatch):
    """
    A gains file reaches the controller node as its <law>.<gain> parameters.

    The graph itself is checked against simulate by test_graph_e2e; experiment merges the
    file over controllers.yaml.
    """
    from suspension_sim.app import graph

    gains = dict(load_gains('tdannc'), lp=30.0, xi=600.0, gamma=[50.0, 0.0, 0.0, 50.0])
    path = tmp_path / 'gains.yaml'
    path.write_text(yaml.safe_dump({'tdannc': {'lp': 30.0, 'xi': 600.0,
                                               'gamma': [50.0, 0.0, 0.0, 50.0]}}))
    assert tuned_gains(path) == {'tdannc': gains}
    assert tuned_gains(None) == {}
    seen = {}

    class Stop(Exception):
        pass

    def fake_run_graph(*args, extra_params=None, **kwargs):
        seen.update(extra_params)
        raise Stop

    monkeypatch.setattr(graph, 'run_graph', fake_run_graph)
    with pytest.raises(Stop):
        main(['graph', '--controller', 'tdannc', '--gains', str(path), '--json'])
    # Only the file's gains are set: the node takes the others from controllers.yaml.
    assert seen == {'controller': {'tdannc.lp': 30.0, 'tdannc.xi': 600.0,
                                   'tdannc.gamma': [50.0, 0.0, 0.0, 50.0]}}


def test_the_quick_tune_is_its_own_checked_section():
    full, quick = load_tune(), load_tune(quick=True)
    assert (quick.budget, quick.population) != (full.budget, full.population)
    assert quick.seed == full.seed and quick.space == full.space
    data = yaml.safe_load(open(full.source))
    data['quick']['budget'] = 0
    with pytest.raises(ConfigError, match='quick.budget'):
        parse_tune(Fields(data, 'tune.yaml'))
    data['quick']['budget'] = 32
    data['quick']['roads'] = ['bump', 'nowhere']
    with pytest.raises(ConfigError, match='quick.roads'):
        parse_tune(Fields(data, 'tune.yaml'))
