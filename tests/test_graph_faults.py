"""The node graph under faults and at run time: a killed controller, a switch, real time."""

import os
from pathlib import Path
import signal
import sys
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from ros_harness import private_context, recorded_steps, spin_until, Tap
from suspension_control.nodes.controller import ControllerNode
from suspension_sim.app.graph import run_graph
from suspension_sim.app.graph_cli import format_graph_report
from suspension_sim.evaluation.simulate import run, Switch
from suspension_sim.nodes.plant import PlantNode
from suspension_sim.nodes.road import RoadNode


@pytest.mark.e2e
@pytest.mark.faults
def test_killed_controller_process_leaves_the_plant_passive_and_finishing():
    killed = []

    def kill_controller(t, processes):
        if t >= 0.4 and not killed:
            processes['controller'].signal(signal.SIGKILL)
            killed.append(t)

    result = run_graph('bump', 'tdc', duration=1.5, timeout=90, progress=False,
                       extra_params={'plant': {'command_timeout': 0.3}},
                       on_progress=kill_controller)
    assert killed
    assert result.exit_codes['controller'] == -signal.SIGKILL
    assert result.exit_codes['plant'] == 0 and result.exit_codes['road'] == 0
    assert result.finished is not None and int(result.finished['steps']) == 1500
    assert int(result.finished['timeouts']) == 1
    # Only the plant's own events have an order (one publisher); other nodes' may interleave.
    kinds = [e['kind'] for e in result.record.events if e['node'] == 'plant']
    assert 'controller_timeout' in kinds and kinds[-1] == 'finished'
    # Before the kill TDC was acting; at the end the plant applies the passive force.
    applied = result.record['applied_force']
    assert np.any(applied[:300] != 0.0)
    assert np.all(applied[-200:] == 0.0)


@pytest.mark.ros
def test_run_time_switch_is_bumpless_and_reported():
    with private_context() as (context, executor):
        road = RoadNode(context=context)
        plant = PlantNode(context=context, parameter_overrides=[
            Parameter('wait_for_subscribers', value=2)])
        law = ControllerNode(context=context, parameter_overrides=[
            Parameter('controller', value='tdc')])
        tap = Tap(context)
        for node in (road, plant, law, tap.node):
            executor.add_node(node)
        assert spin_until(executor, lambda: plant.stepper.t >= 0.15, 60)
        result = law.set_parameters([Parameter('controller', value='tdannc')])[0]
        assert result.successful, result.reason
        refused = law.set_parameters([Parameter('tdannc.mass_estimate', value=500.0)])[0]
        assert not refused.successful and 'mass_estimate' in refused.reason
        assert spin_until(executor, lambda: plant.done, 120)
        assert spin_until(executor, lambda: 'finished' in tap.kinds(), 10)
        switches = [e for e in tap.events if e['kind'] == 'controller_switch']
        assert len(switches) == 1 and switches[0]['to'] == 'tdannc'
        applied = tap.applied_array()
        for node in (road, plant, law, tap.node):
            node.destroy_node()
    t_switch = float(switches[0]['t'])
    k = int(round(t_switch / 0.001))
    steps = np.abs(np.diff(applied))
    reference = np.abs(np.diff(run('bump', 'tdc')['force']))
    # No jump at the switch beyond the largest one-step change of a normal run.
    assert steps[k - 2:k + 3].max() <= reference.max()
    # And the run is the in-process one with the same switch: the event carries the stamp
    # of the first sample the new law answered.
    switched = run('bump', 'tdc', switches=[Switch(t_switch, 'tdannc')])
    np.testing.assert_allclose(applied, switched['force'][:-1], atol=1e-9)


@pytest.mark.e2e
def test_real_time_mode_follows_the_wall_clock_and_reports_its_timing(tmp_path):
    start = time.monotonic()
    result = run_graph('bump', 'passive', mode='realtime', duration=2.0, timeout=90,
                       progress=False, bag=str(tmp_path / 'bag'))
    assert result.ok, (result.exit_codes, result.notes)
    finished = result.finished
    assert int(finished['steps']) == 2000
    for key in ('late', 'missed', 'controller_misses', 'plant_held_commands',
                'jitter_p50_ms', 'jitter_p99_ms', 'jitter_max_ms', 'lateness_p99_ms'):
        assert key in finished
    # 2 s of sim time took at least 2 s of wall time, and did not lag far behind.
    assert result.loop_seconds >= 1.9
    assert time.monotonic() - start >= 2.0
    # Every node of the run says which real-time measures it took, or why not.
    setups = {e['node']: e for e in result.record.events if e['kind'] == 'realtime_setup'}
    assert set(setups) == {'plant', 'controller', 'road', 'recorder'}

    def state(node, measure):
        return setups[node][measure].split(':')[0]

    pinned = len(os.sched_getaffinity(0)) > 1
    # The plant: the process's measures, its loop's clock and priority, pinned to a core.
    for measure in ('gc', 'mlock', 'priority', 'clock', 'loop_priority', 'gil') + (
            ('cpu',) if pinned else ()):
        assert state('plant', measure) in ('applied', 'refused'), setups['plant']
    # The controller: FIFO below the plant's loop, not pinned.
    for measure in ('gc', 'mlock', 'priority'):
        assert state('controller', measure) in ('applied', 'refused'), setups['controller']
    assert state('controller', 'cpu') == 'off'
    # The road (SCHED_BATCH) and the recorder (normal priority) off the plant's core.
    assert state('road', 'priority') in ('applied', 'refused') and state('recorder',
                                                                         'priority') == 'off'
    for node in ('road', 'recorder'):
        assert state(node, 'gc') == state(node, 'mlock') == 'off'
        assert state(node, 'cpu') in (('applied', 'refused') if pinned else ('off',))
    # The recorder got every state: nothing lost off the loop's core.
    assert recorded_steps(tmp_path / 'bag') == list(range(2001))


@pytest.mark.e2e
def test_a_real_time_run_starts_its_clock_at_the_controllers_first_answer():
    # A controller whose start-up outlasts the command timeout, as its real-time measures
    # may: the plant re-offers sample 0 and starts the clock at its answer, so no step is
    # integrated before it (there used to be hundreds, passive). Later deadline misses or
    # timeouts are the loaded machine's, not asserted.
    force, setup = 25.0, 0.8            # N; s, beyond the plant's command timeout
    slow = Path(__file__).resolve().parent / 'controllers' / 'slow_start.py'
    result = run_graph('bump', 'external', mode='realtime', duration=1.0, timeout=120,
                       progress=False, controller_cmd=f'{sys.executable} {slow} {force} {setup}')
    assert result.ok, (result.exit_codes, result.notes)
    finished = result.finished
    assert int(finished['steps']) == 1000
    assert float(finished['first_answer_wait_s']) >= setup
    assert (f"clock started at the controller's first answer, "
            f"{float(finished['first_answer_wait_s']):.3f} s after") in format_graph_report(result)
    assert result.loop_seconds >= 0.9
    plant = [e for e in result.record.events if e['node'] == 'plant']
    first_timeout = min((float(e['t']) for e in plant if e['kind'] == 'controller_timeout'),
                        default=np.inf)
    # Index i: the force over the step that ended at t_i; each one to the first timeout the
    # controller's (held over a missed deadline: its own force still).
    record = result.record
    driven = record['applied_force'][1:][record.t[1:] <= first_timeout]
    assert driven.size and np.all(driven == force), np.flatnonzero(driven != force)[:10]
