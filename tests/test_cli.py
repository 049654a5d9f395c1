"""The ``suspension simulate`` command."""

import json

import pytest
from suspension_sim.app.cli import main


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
    (['simulate', '--controller', 'lqr'], 'valid: passive'),
    (['simulate', '--mass', 'huge'], 'unknown mass schedule'),
    (['simulate', '--set', 'gamma'], 'NAME=VALUE'),
])
def test_user_errors_are_one_line(capsys, argv, word):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and word in err
