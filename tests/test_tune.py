"""
``suspension tune``: constrained PSO on batched runs, several seeds, feasibility first.

Every controller is tuned with ``tune.yaml``'s quick tune (two short roads, a small swarm,
two seeds) so that the test takes seconds; the objective and the constraints are those of
the full tune (whole runs on the testbed plant, Wk comfort, the criteria.yaml limits).
"""

from dataclasses import replace
import math

import numpy as np
import pytest
from suspension_control.registry import controller_names, load_gains
from suspension_msgs_py.config import ConfigError, Fields
from suspension_sim.app.cli import main
from suspension_sim.app.experiment import tuned_gains
from suspension_sim.app.tune import tune_controller, tuning_roads, write_outputs
from suspension_sim.app.tune_config import load_tune, parse_tune, scenario_variant
from suspension_sim.evaluation.criteria import load_criteria
from suspension_sim.evaluation.objective import (better, evaluate, objective, rank, road_set,
                                                 total_violation)
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario
import yaml

TUNED = [name for name in controller_names() if name != 'passive']


@pytest.fixture(scope='module')
def setting():
    config = load_tune(quick=True)
    plant = load_plant()
    return config, plant, tuning_roads(config, plant)


class Tuned(dict):
    """Each law's quick tune, run when a test first asks for it."""

    def __init__(self, setting):
        super().__init__()
        self.setting = setting

    def __missing__(self, name):
        config, plant, roads = self.setting
        self[name] = tune_controller(name, config, plant=plant, roads=roads,
                                     show_progress=False)
        return self[name]


@pytest.fixture(scope='module')
def results(setting):
    # Tuned law by law inside the tests that use them, not all in one fixture: each test's
    # time limit then covers one law's tune (on a loaded machine all of them took > 300 s).
    return Tuned(setting)


def test_the_objective_on_a_hand_computed_case():
    # Two candidates on two roads: J is the mean comfort ratio, G the worst road per limit.
    evaluation = {
        'comfort': np.array([[0.5, 0.7], [0.2, np.nan]]),
        'g': {'road_holding': np.array([[-0.1, 0.2], [-0.5, -0.5]]),
              'lift_off': np.array([[0.0, 0.0], [0.0, 0.0]]),
              'travel': np.array([[-0.3, -0.6], [-0.1, -0.2]]),
              'actuator': np.array([[-1.0, -1.0], [-1.0, -1.0]])}}
    value, limits = objective(evaluation, failure_value=1000.0)
    assert value[0] == pytest.approx(0.6)
    np.testing.assert_allclose(limits[0], [0.2, 0.0, -0.3, -1.0])
    assert value[1] == 1000.0 and (limits[1] == 1000.0).all()   # a run that blew up
    np.testing.assert_allclose(total_violation(limits), [0.2, 4000.0])


def test_the_ranking_is_feasibility_first():
    # A feasible candidate beats any infeasible one, whatever its J; infeasible ones rank
    # by their total violation, feasible ones by J.
    values = [0.1, 0.9, 0.5, 0.05]
    limits = np.array([[0.3, 0, 0, 0], [-0.1, 0, -1, -1], [-0.2, 0, -1, -1],
                       [0.1, 0.1, 0, 0]])
    assert list(rank(values, limits)) == [2, 1, 3, 0]
    assert better(0.9, 0.0, 0.1, 0.01)       # feasible beats a better J that is not
    assert better(0.9, 0.1, 0.1, 0.2)        # less violation wins between infeasible ones
    assert not better(0.6, 0.0, 0.5, 0.0)


def test_a_tuning_road_where_passive_is_infeasible_is_refused():
    plant, criteria = load_plant(), load_criteria()
    class_d = scenario_variant(load_scenario('random_d'), duration=2.0)
    with pytest.raises(ConfigError, match=r"road 'random_d'.*rms F_dyn / F_static"):
        road_set([class_d], plant, criteria)
    data = yaml.safe_load(open(load_tune().source))
    data['roads'].append({'scenario': 'random_d', 'class': 'D', 'seeds': [9],
                          'duration': 2.0})
    path = load_tune().source.replace('tune.yaml', '')
    config = parse_tune(Fields(data, f'{path}tune.yaml'))
    with pytest.raises(ConfigError, match=r"tune.yaml: road 'iso_D_20ms_s9'"):
        tuning_roads(config, plant)


@pytest.mark.parametrize('controller', TUNED)
def test_tuned_gains_rank_above_the_printed_ones(controller, results, setting):
    config, plant, roads = setting
    result = results[controller]
    assert [s.seed for s in result.seeds] == list(config.seeds)
    assert all(s.evaluations <= config.budget for s in result.seeds)   # the same budget
    assert not better(result.printed_value, result.printed_cv, result.tuned_value,
                      result.tuned_cv)
    # The reported figures are those of the written gains, evaluated afresh.
    value, limits = objective(evaluate(controller, [result.gains], roads),
                              config.failure_value)
    assert value[0] == pytest.approx(result.tuned_value, rel=1e-12)
    assert total_violation(limits)[0] == pytest.approx(result.tuned_cv, rel=1e-12, abs=0)
    value, limits = objective(evaluate(controller, [load_gains(controller)], roads),
                              config.failure_value)
    assert value[0] == pytest.approx(result.printed_value, rel=1e-12)


def test_the_time_delay_laws_tune_their_mass_estimate(results):
    for name in ('tdc', 'nnc', 'tdannc'):
        assert 'mass_estimate' in results[name].searched
    assert 'mass_estimate' not in results['skyhook'].gains


def test_same_seeds_same_gains(setting, results):
    config, plant, roads = setting
    again = tune_controller('skyhook', config, plant=plant, roads=roads, show_progress=False)
    assert again.gains == results['skyhook'].gains


def test_a_seed_stops_when_it_stalls(setting):
    config, plant, roads = setting
    long = replace(config, generations=40, stall_generations=2, stall_tolerance=0.5,
                   seeds=(1,))
    result = tune_controller('skyhook', long, plant=plant, roads=roads, show_progress=False)
    (seed,) = result.seeds
    assert seed.stalled and seed.generations < long.generations
    assert seed.evaluations == seed.generations * long.population


def test_outputs_are_accepted_by_simulate(results, setting, tmp_path, capsys):
    config = setting[0]
    written = write_outputs([results[name] for name in TUNED], config, tmp_path)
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
    assert len(result.seeds) == 1       # one NSGA-II seed, the budget of one PSO seed
    assert result.front and all({'comfort', 'road_holding', 'c_sky'} <= set(p)
                                for p in result.front)
    comforts = [p['comfort'] for p in result.front]
    holdings = [p['road_holding'] for p in result.front]
    assert comforts == sorted(comforts)
    # Non-dominated: better comfort costs road holding along the front.
    assert all(b >= a - 1e-12 for a, b in zip(holdings[1:], holdings[:-1]))
    assert math.isfinite(result.tuned_value)


def test_bad_tune_settings_are_refused(tmp_path, capsys):
    data = yaml.safe_load(open(load_tune().source))
    data['space']['tdc'] = {'lp': [10.0, 1.0, 'log']}
    with pytest.raises(ConfigError, match='space.tdc.lp: low must be below high'):
        parse_tune(Fields(data, 'tune.yaml'))
    data['space']['tdc'] = {'gamma': [0.0, 1.0, 'linear']}
    with pytest.raises(ConfigError, match='not a numeric gain of tdc'):
        parse_tune(Fields(data, 'tune.yaml'))
    data = yaml.safe_load(open(load_tune().source))
    data['held_out'].append({'scenario': 'bump'})
    with pytest.raises(ConfigError, match="held_out: road 'bump' is also a tuning road"):
        parse_tune(Fields(data, 'tune.yaml'))
    data = yaml.safe_load(open(load_tune().source))
    data['roads'][0] = {'scenario': 'bump', 'class': 'B'}
    with pytest.raises(ConfigError, match=r'roads\[0\].scenario: class, speed and seeds'):
        parse_tune(Fields(data, 'tune.yaml'))
    assert main(['tune', '--controller', 'tdc', '--seeds', 'x', '--out', str(tmp_path)]) == 2
    assert '--seeds' in capsys.readouterr().err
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
    assert quick.space == full.space and quick.margin == full.margin
    data = yaml.safe_load(open(full.source))
    data['quick']['generations'] = 0
    with pytest.raises(ConfigError, match='quick.generations'):
        parse_tune(Fields(data, 'tune.yaml'))
    data['quick']['generations'] = 3
    data['quick']['roads'] = [{'scenario': 'bump'}, {'scenario': 'nowhere'}]
    with pytest.raises(ConfigError, match=r'quick.roads\[1\].scenario'):
        parse_tune(Fields(data, 'tune.yaml'))
