"""
Lockstep loop composed in one process, and as separate processes: both equal ``simulate``.

Bit for bit: every state channel of the graph's record is ``numpy.array_equal`` to the
in-process reference run's, and every stamp is the reference's step time in ns.
"""

import dataclasses

import numpy as np
import pytest
from ros_harness import recorded_steps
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


@pytest.mark.e2e
def test_real_time_composed_loop_takes_the_process_measures_once_and_records_everything(
        tmp_path):
    result = run_graph('bump', CONTROLLER, mode='realtime', duration=DURATION, timeout=90,
                       progress=False, composed=True, bag=str(tmp_path / 'bag'))
    assert result.ok, (result.exit_codes, result.notes)
    assert set(result.exit_codes) == {'recorder', 'plant'}
    finished = result.finished
    assert int(finished['steps']) == 1000
    assert 'controller_misses' in finished and 'plant_held_commands' in finished
    setups = {e['node']: e for e in result.record.events if e['kind'] == 'realtime_setup'}
    # One process: the plant's measures are the process's (the road and the controller in
    # it take none of their own); the recorder runs in its own, off the loop's core.
    for measure in ('gc', 'mlock', 'priority', 'clock', 'loop_priority', 'gil'):
        assert setups['plant'][measure].split(':')[0] in ('applied', 'refused'), setups
    assert all(setups['controller'][m].startswith('off') for m in ('gc', 'mlock', 'priority'))
    assert 'road' not in setups and 'recorder' in setups
    # The recorder, off the loop's core, got every state. (Read from the bag: its summary
    # event may still be on its way when the run ends.)
    assert recorded_steps(tmp_path / 'bag') == list(range(1001))
