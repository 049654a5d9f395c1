"""
Lockstep loop composed in one process, and as separate processes: both equal ``simulate``.

Bit for bit: every state channel of the graph's record is ``numpy.array_equal`` to the
in-process reference run's, and every stamp is the reference's step time in ns.
"""

import dataclasses

import numpy as np
import pytest
from suspension_control.registry import controller_names
from suspension_sim.app import composed
from suspension_sim.app.graph import run_graph
from suspension_sim.evaluation.simulate import run
from suspension_sim.scenario import load_scenario

CONTROLLER = 'tdc' if 'tdc' in controller_names() else 'passive'
DURATION = 1.0


@pytest.mark.e2e
@pytest.mark.parametrize('together', [True, False], ids=['composed', 'separate'])
def test_lockstep_graph_is_bit_exact_with_simulate(together, tmp_path):
    result = run_graph('bump', CONTROLLER, duration=DURATION, progress=False,
                       composed=together, bag=str(tmp_path / 'bag'))
    assert result.ok, (result.exit_codes, result.notes)
    expected = {'recorder', 'plant'} | (set() if together else {'road', 'controller'})
    assert set(result.exit_codes) == expected
    assert result.finished['timeouts'] == 0
    scenario = dataclasses.replace(load_scenario('bump'), duration=DURATION,
                                   score_end=DURATION)
    reference = run(scenario, CONTROLLER)
    record = result.record
    assert np.array_equal(np.round(record.t * 1e9), np.round(reference.t * 1e9))
    common = set(reference.channels) & set(record.channels)
    assert {'body_position', 'wheel_position', 'body_acceleration', 'deflection',
            'tire_load', 'applied_force'} <= common
    for name in sorted(common):
        assert np.array_equal(record.channels[name], reference.channels[name]), name


def test_composed_refuses_unknown_nodes_or_a_loop_without_the_plant(capsys):
    assert composed.main(['composed', 'road', 'sensor', '--ros-args']) == 2
    assert composed.main(['composed', 'road', 'controller']) == 2
    assert 'the plant included' in capsys.readouterr().err


def test_composed_command_gives_each_node_its_own_parameters():
    argv = composed.command({'plant': {'scenario': 'bump', 'duration': 1.0},
                             'controller': {'controller': 'tdc'}})
    assert argv[1:5] == ['-m', composed.MODULE, 'plant', 'controller']
    assert argv[argv.index('--ros-args') + 1:] == [
        '-p', 'plant:scenario:=bump', '-p', 'plant:duration:=1.0',
        '-p', 'controller:controller:=tdc']
