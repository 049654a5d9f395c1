"""``suspension graph``: road, plant and controller as processes reproduce ``simulate``."""

import dataclasses
import json
import os
import shlex
import subprocess
import sys

from numpy.testing import assert_allclose
import pytest
from suspension_control.registry import controller_names, load_gains
from suspension_msgs_py import topics
from suspension_sim.app import processes
from suspension_sim.app.cli import main, whole_run_document
from suspension_sim.evaluation.criteria import load_criteria
from suspension_sim.evaluation.scores import score_result
from suspension_sim.evaluation.simulate import run
from suspension_sim.params import load_plant
from suspension_sim.scenario import load_scenario

pytestmark = pytest.mark.e2e

CONTROLLER = 'tdc' if 'tdc' in controller_names() else 'passive'
DURATION = 1.0


def suspension(*args, env=None, timeout=120):
    """Return the command line in a subprocess (it inherits the test run's ROS domain)."""
    return subprocess.run([sys.executable, '-m', 'suspension_sim.app.cli', *args],
                          capture_output=True, text=True, timeout=timeout, env=env)


def test_graph_reproduces_simulate(tmp_path):
    # Recorded: the whole run is judged from the bag (the graph keeps no states itself).
    proc = suspension('graph', '--scenario', 'bump', '--controller', CONTROLLER,
                      '--duration', str(DURATION), '--timeout', '60', '--json',
                      '--bag', str(tmp_path / 'run'))
    assert proc.returncode == 0, proc.stderr[-4000:]
    report = json.loads(proc.stdout)
    assert report['exit_codes'] == {'road': 0, 'plant': 0, 'controller': 0, 'recorder': 0}, \
        proc.stderr
    assert 'finished' in [e['kind'] for e in report['events']]
    assert report['finished']['steps'] == 1000 and report['finished']['timeouts'] == 0
    assert report['steps'] == 1000 and report['steps_per_second'] > 0
    scenario = dataclasses.replace(load_scenario('bump'), duration=DURATION,
                                   score_end=DURATION)
    reference = score_result(run(scenario, CONTROLLER))
    assert report['score_window'] == [0.0, DURATION]
    assert set(report['scores']) == set(reference)
    for name, value in reference.items():
        assert_allclose(report['scores'][name], value, rtol=1e-9, err_msg=name)
    # The whole run is judged against the testbed's limits as simulate judges it.
    whole = whole_run_document(run(scenario, CONTROLLER), load_plant(), load_criteria(),
                               scenario)
    assert report['whole_run']['limits_broken'] == whole.pop('limits_broken')
    whole.update({f'g_{k}': v for k, v in whole.pop('constraints').items()})
    got = dict(report['whole_run'])
    got.update({f'g_{k}': v for k, v in got.pop('constraints').items()})
    assert set(got) == set(whole) | {'limits_broken'}
    for name, value in whole.items():
        assert_allclose(got[name], value, rtol=1e-9, err_msg=name)


def test_a_controller_breaking_the_testbed_limits_is_said_plainly_with_status_0(tmp_path):
    broken = os.path.join(os.path.dirname(__file__), 'controllers', 'broken.py')
    command = f'{sys.executable} {broken} wrong_sign'
    proc = suspension('graph', '--duration', str(DURATION), '--timeout', '120',
                      '--controller-cmd', command, '--bag', str(tmp_path / 'run'), timeout=240)
    assert proc.returncode == 0, proc.stderr[-4000:]
    lines = proc.stdout.splitlines()
    [limits] = [line for line in lines if line.startswith('whole run (paper plant): ')]
    assert limits.endswith(' broken') and 'travel' in limits.rpartition('testbed limits: ')[2]
    [warning] = [line for line in lines if line.startswith('warning: ')]
    assert "the controller broke the testbed's limits (" in warning
    assert warning.endswith('; check it with: suspension check-controller --controller-cmd '
                            + shlex.quote(command))


def test_without_a_bag_the_whole_run_verdict_says_how_to_have_it():
    proc = suspension('graph', '--duration', '0.2', '--timeout', '60')
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert not [line for line in proc.stdout.splitlines() if line.startswith('whole run (')]
    assert ('whole run: no verdict on the testbed limits (the states were not kept, to bound '
            'memory, and no bag was recorded: add --bag to have it)') in proc.stdout


def test_set_overrides_a_gain_in_graph_as_in_simulate():
    proc = suspension('graph', '--controller', 'tdc', '--set', 'lp=12', '--duration',
                      str(DURATION), '--timeout', '60', '--json')
    assert proc.returncode == 0, proc.stderr[-4000:]
    report = json.loads(proc.stdout)
    [active] = [e for e in report['events'] if e['kind'] == 'controller_active']
    assert float(active['tdc.lp']) == 12.0
    scenario = dataclasses.replace(load_scenario('bump'), duration=DURATION,
                                   score_end=DURATION)
    gains = {**load_gains('tdc'), 'lp': 12.0}
    for name, value in score_result(run(scenario, 'tdc', gains)).items():
        assert_allclose(report['scores'][name], value, rtol=1e-9, err_msg=name)


def test_run_graph_hands_the_processes_to_a_hook():
    from suspension_sim.app.graph import run_graph
    from suspension_sim.app.graph_cli import format_graph_report

    seen = []
    result = run_graph('bump', 'passive', duration=0.5, timeout=60, progress=False,
                       on_progress=lambda t, procs: seen.append(
                           (t, {n: p.pid for n, p in procs.items()}, procs['plant'].running())))
    assert result.ok, (result.exit_codes, result.notes)
    assert result.log_dir is None      # the temporary logs of a good run are removed
    times = [t for t, _, _ in seen]
    assert times == sorted(times) and times[-1] == pytest.approx(0.5)
    assert seen[0][1] == result.pids and seen[0][2]
    assert set(result.record.channels) == set(topics.STATE_CHANNELS)
    assert len(result.record.t) == 501
    assert_allclose(result.record.t, [k / 1000 for k in range(501)], rtol=0, atol=1e-12)
    text = format_graph_report(result)
    assert 'bump / passive (lockstep graph' in text and 'acc_rms' in text
    assert 'testbed limits: kept' in text and 'warning' not in text
    assert 'exit codes: road 0, plant 0, controller 0' in text


@pytest.mark.parametrize('argv, word', [
    (['--controller', 'lqe'], 'unknown controller'),
    (['--scenario', 'nowhere'], 'unknown scenario'),
    (['--mass', 'huge'], 'unknown mass schedule'),
    (['--duration', '-1'], 'duration'),
    (['--controller', 'tdc', '--set', 'lpp=12'], "lpp: unknown gain for controller 'tdc'"),
    (['--controller', 'tdc', '--set', 'lp=-1'], 'lp: must be greater than 0'),
    (['--controller-cmd', 'true', '--set', 'lp=12'], 'an external controller takes its own'),
])
def test_user_errors_start_nothing(tmp_path, argv, word):
    # Every run makes its log directory under TMPDIR before starting a node: an empty
    # TMPDIR shows no node was started.
    proc = suspension('graph', *argv, env={**os.environ, 'TMPDIR': str(tmp_path)}, timeout=60)
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1 and word in err, err
    assert proc.stdout == ''
    assert list(tmp_path.iterdir()) == []


def test_unknown_controller_is_refused_before_any_process(monkeypatch, capsys):
    def refuse(*args, **kwargs):
        raise AssertionError(f'a process was started: {args}')

    monkeypatch.setattr(processes.subprocess, 'Popen', refuse)
    assert main(['graph', '--controller', 'lqe']) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "unknown controller 'lqe'" in err
