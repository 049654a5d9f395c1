"""
Each rule of ``suspension check-controller`` fails on a controller built to break it.

The controllers are ``tests/controllers/broken.py KIND``: the template's skyhook, each with
one fault. Only the rule at stake is run (``--rules``), each controller started as a
user's controller is, by its command.
"""

from pathlib import Path
import re
import sys

import pytest
from suspension_sim.app.check_run import check_controller

BROKEN = Path(__file__).resolve().parent / 'controllers' / 'broken.py'

pytestmark = pytest.mark.e2e


@pytest.mark.parametrize('kind, rule, words', [
    ('wrong_stamp', 'stamps', 'stamp each force with header.stamp'),
    ('double_step', 'once', 'the law stepped again'),
    ('nan', 'finite', 'non-finite forces, the first nan'),
    ('wrong_sign', 'sign', 'is the sign reversed?'),
    ('slow_lockstep', 'deadline', 'the plant would have gone passive'),
    ('slow_realtime', 'realtime', 'falls behind the 1 kHz period'),
    ('monotonic', 'mode-switch', 'a new run starts again at t = 0'),
    ('fails_on_sigint', 'sigint', 'exit status 1 on SIGINT'),
])
def test_a_controller_built_to_break_a_rule_fails_it(kind, rule, words, tmp_path):
    result = check_controller(f'{sys.executable} {BROKEN} {kind}', [rule],
                              log_dir=tmp_path)
    [verdict] = result.verdicts
    assert verdict.rule == rule and not verdict.passed, verdict.detail
    assert words in verdict.detail
    assert not result.ok and result.node == f'broken_{kind}'


def test_the_command_line_exits_1_when_a_rule_fails(tmp_path, capfd):
    from suspension_sim.app.cli import main

    status = main(['check-controller', '--controller-cmd', f'{sys.executable} {BROKEN} '
                   'wrong_sign', '--rules', 'sign', '--log-dir', str(tmp_path)])
    out = capfd.readouterr().out
    assert status == 1 and 'FAIL  sign' in out and '1 rules: 0 passed, 1 failed' in out


def test_a_sample_left_unanswered_is_offered_again_and_the_time_lost_fails_the_deadline(
        tmp_path):
    # deaf_once ignores sample 100 once, as if its state or its answer were lost: the probe
    # offers it again after RESEND_AFTER, the stretch goes on, and only the deadline fails.
    result = check_controller(f'{sys.executable} {BROKEN} deaf_once', ['stamps', 'deadline'],
                              log_dir=tmp_path)
    stamps, deadline = result.verdicts
    assert stamps.passed, stamps.detail
    # Sample 100 at least; on a starved machine other answers can take over 1 s too.
    resent = re.search(r'\((\d+) offered again after 1 s without an answer', stamps.detail)
    assert resent and int(resent.group(1)) >= 1, stamps.detail
    assert not deadline.passed and 'the plant would have gone passive' in deadline.detail
