"""The ``suspension simulate`` command."""

import json
import os
from pathlib import Path
import shutil
import subprocess
import sys

import pytest
from suspension_msgs_py.config import config_dir
from suspension_sim.app import graph
from suspension_sim.app.cli import main
from suspension_sim.app.inputs import resolve_scenario


def test_simulate_json_prints_the_scores(capsys):
    assert main(['simulate', '--scenario', 'bump', '--controller', 'passive', '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    assert report['scenario'] == 'bump' and report['controller'] == 'passive'
    assert report['score_window'] == [0.0, 1.0]
    assert set(report['scores']) == {'acc_max', 'acc_min', 'acc_rms', 'defl_max', 'defl_std',
                                     'fdyn_max', 'fdyn_rms'}
    assert report['scores']['acc_rms'] == pytest.approx(1.97, rel=0.05)


def test_simulate_table_is_readable(capsys):
    assert main(['simulate', '--scenario', 'sine']) == 0
    out = capsys.readouterr().out
    assert 'sine / passive' in out and 'acc_rms' in out and 'm/s^2' in out


@pytest.mark.parametrize('argv, word', [
    (['simulate', '--scenario', 'nowhere'], 'unknown scenario'),
    (['simulate', '--controller', 'lqe'], 'valid: passive'),
    (['simulate', '--mass', 'huge'], 'unknown mass schedule'),
    (['simulate', '--set', 'gamma'], 'NAME=VALUE'),
])
def test_user_errors_are_one_line(capsys, argv, word):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err


BAGS = Path(__file__).resolve().parent.parent / 'bags'


def _graph_folders():
    """Return the log folders of graph runs of this session (conftest sends them there)."""
    return set(Path(graph.LOGS_PARENT).iterdir())


@pytest.mark.faults
def test_graph_refuses_a_road_bag_of_another_scenario_before_starting_nodes(capsys):
    # It used to drive the random road and label and score the run as 'sine'.
    before = _graph_folders()
    road = str(BAGS / 'random_d_tdannc')
    assert main(['graph', '--scenario', 'sine', '--road-from', road]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "recorded for scenario 'random_d', not 'sine'" in line and road in line
    assert _graph_folders() == before           # no node was started
    assert resolve_scenario(None, road) == 'random_d'
    assert resolve_scenario('random_d', road) == 'random_d'
    assert resolve_scenario(None, None) == 'bump'


@pytest.mark.faults
def test_graph_refuses_a_bad_gain_in_one_line_before_starting_nodes(
        tmp_path, monkeypatch, capsys):
    shutil.copytree(config_dir(), tmp_path / 'config')
    gains = tmp_path / 'config' / 'controllers.yaml'
    gains.write_text(gains.read_text().replace('lp: 10.1409', 'lp: abc', 1))
    monkeypatch.setenv('SUSPENSION_CONFIG_DIR', str(tmp_path / 'config'))
    before = _graph_folders()
    assert main(['graph', '--controller', 'tdc']) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert f"{gains}: tdc.lp: expected a number (got 'abc')" in line
    assert _graph_folders() == before
    assert main(['simulate', '--controller', 'tdc']) == 2
    assert f'{gains}: tdc.lp: expected a number' in capsys.readouterr().err


def test_a_closed_stdout_ends_quietly_as_a_shell_tool_does():
    # `suspension simulate | head`: the reader gone before the output is written.
    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run([sys.executable, '-m', 'suspension_sim.app.cli', 'simulate',
                               '--scenario', 'bump', '--controller', 'passive'],
                              stdout=write, stderr=subprocess.PIPE, text=True, timeout=120,
                              cwd=Path(__file__).resolve().parent.parent)
    finally:
        os.close(write)
    assert done.returncode == 141
    assert 'Traceback' not in done.stderr and 'BrokenPipe' not in done.stderr, done.stderr


@pytest.mark.parametrize('command', ['graph', 'simulate', 'score'])
def test_a_stray_argument_is_refused_with_the_subcommands_usage(capsys, command):
    args = [command, 'runs/a'] if command == 'score' else [command]
    with pytest.raises(SystemExit) as caught:
        main([*args, '--no-such-option', 'x'])
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f'usage: suspension {command} ')
    assert err.splitlines()[-1] == (f'suspension {command}: error: unrecognized arguments: '
                                    '--no-such-option x')


def test_set_is_one_option_of_simulate_and_graph():
    from suspension_sim.app.cli import build_parser

    parser = build_parser()
    for command in ('simulate', 'graph'):
        args = parser.parse_args([command, '--set', 'lp=12', '--set', 'ld=3'])
        assert args.set == ['lp=12', 'ld=3']
