"""
``suspension check-controller``: the rules judged on records, and the template passing all.

The rules are judged on what the probe records (offers and answers with their wall times);
here on records made by hand, so that each verdict is seen both ways without ROS, then on
the project's controller template, started by its command as a user's controller is. Each
rule failing on a controller built to break it: ``tests/test_check_controller_rules.py``.
"""

import math
import os
from pathlib import Path
import sys

import pytest
from suspension_msgs_py.config import ConfigError
from suspension_sim.app import conformance
from suspension_sim.app.probe import Answer, Offer, Stop, Stretch

EXAMPLE = Path(__file__).resolve().parent.parent / 'examples' / 'external_controller'
STEP_NS = 1_000_000


def stretch(answers, samples=3, mode='lockstep', reoffer=(), velocity=0.1):
    """
    Return samples 0.. offered 1 ms of wall time apart, with ``answers``.

    ``answers``: (sample, force in N, ms of wall time after its offer).
    """
    made = Stretch('made', mode, STEP_NS)
    offers = [Offer(k, k * STEP_NS, k * 1e-3, False, velocity) for k in range(samples)]
    offers += [Offer(k, k * STEP_NS, (k + 0.5) * 1e-3, True, velocity) for k in reoffer]
    for offer in sorted(offers, key=lambda o: o.at):
        made.offers.append(offer)
        made.offered_at.setdefault(offer.ns, offer.at)
    made.take(sorted((Answer(round(k * STEP_NS), force, k * 1e-3 + delay * 1e-3)
                      for k, force, delay in answers), key=lambda a: a.at))
    return made


GOOD = [(0, -1.0, 0.2), (1, -2.0, 0.2), (2, -3.0, 0.2)]


def test_stamps_pass_when_each_sample_is_answered_and_fail_on_a_foreign_or_missing_answer():
    assert conformance.check_stamps(stretch(GOOD)).passed
    ahead = conformance.check_stamps(stretch(GOOD + [(3, -4.0, -2.5)]))
    assert not ahead.passed and 'stamped for no sample offered' in ahead.detail
    missing = conformance.check_stamps(stretch(GOOD[:2]))
    assert not missing.passed and 'sample 2' in missing.detail


def test_once_fails_on_a_reoffer_answered_differently_or_a_trajectory_that_moved():
    reference = stretch(GOOD)
    assert conformance.check_once(stretch(GOOD + [(1, -2.0, 0.7)], reoffer=[1]),
                                  reference).passed
    stepped = conformance.check_once(stretch(GOOD + [(1, -2.5, 0.7)], reoffer=[1]), reference)
    assert not stepped.passed and 'sample 1 re-offered' in stepped.detail
    moved = conformance.check_once(stretch([(0, -1.0, 0.2), (1, -2.0, 0.2), (2, -3.5, 0.2)]),
                                   reference)
    assert not moved.passed and 'from sample 2 on' in moved.detail


def test_finite_sign_deadline_and_sigint_verdicts_go_both_ways():
    assert conformance.check_finite([stretch(GOOD)]).passed
    assert not conformance.check_finite([stretch(GOOD + [(2, math.inf, 0.3)])]).passed
    assert conformance.check_sign(stretch(GOOD, velocity=0.2), 1e-3).passed
    wrong = conformance.check_sign(stretch([(k, -f, d) for k, f, d in GOOD], velocity=0.2),
                                   1e-3)
    assert not wrong.passed and 'sign' in wrong.detail and 'positive force' in wrong.detail
    assert not conformance.check_sign(stretch([(k, 0.0, d) for k, _, d in GOOD]), 1e-3).passed
    assert conformance.check_deadline(stretch(GOOD)).passed
    late = 1e3 * conformance.COMMAND_TIMEOUT + 1.0
    assert not conformance.check_deadline(stretch(GOOD[:2] + [(2, -3.0, late)])).passed
    assert conformance.check_sigint(Stop(0, 'SIGINT', 0.2)).passed
    assert not conformance.check_sigint(Stop(1, 'SIGINT', 0.2)).passed
    assert not conformance.check_sigint(Stop(0, 'SIGTERM', 7.0)).passed


def test_realtime_fails_a_controller_that_falls_behind_the_period():
    samples = 200
    keeps_up = stretch([(k, -1.0, 0.4) for k in range(samples)], samples, 'realtime')
    assert conformance.check_realtime(keeps_up).passed
    # One answer per 5 ms of wall time, to the samples in turn: ever further behind.
    slow = stretch([(k, -1.0, 4.0 * k + 0.4) for k in range(samples // 5)], samples, 'realtime')
    verdict = conformance.check_realtime(slow)
    assert not verdict.passed and 'falls behind' in verdict.detail
    assert conformance.realtime_measures(slow)['median_age'] > conformance.REALTIME_MEDIAN_AGE


def test_mode_switch_fails_on_an_answer_of_the_run_before():
    first = stretch(GOOD)
    # After its answer to the new run's sample 0, one with the last stamp of the run before.
    stale = stretch(GOOD + [(2, -3.0, -1.5)])
    stale.follows = True
    verdict = conformance.check_mode_switch(first, stale, stretch(GOOD))
    assert not verdict.passed and 'a new run starts again at t = 0' in verdict.detail
    # Before it: sent before it saw the new run, as a real-time node's timer does.
    early = stretch(GOOD + [(2, -3.0, -1.9)])
    early.follows = True
    assert conformance.check_mode_switch(first, early, stretch(GOOD)).passed
    early.follows = False
    assert not conformance.check_mode_switch(first, early, stretch(GOOD)).passed


def test_rules_and_commands_are_refused_in_one_line(capfd):
    from suspension_sim.app.cli import main

    assert conformance.parse_rules('sign, stamps') == ['stamps', 'sign']
    with pytest.raises(ConfigError, match='unknown rule'):
        conformance.parse_rules('stamps,speed')
    assert main(['check-controller', '--controller-cmd', 'no_such_program_here']) == 2
    assert main(['check-controller', '--controller-cmd', 'x', '--rules', 'speed']) == 2
    err = capfd.readouterr().err
    assert 'no such program' in err and 'unknown rule' in err and 'Traceback' not in err


def test_untimed_leaves_out_the_timed_rules_and_a_timed_verdict_shows_the_load():
    untimed = conformance.parse_rules(None, untimed=True)
    assert untimed == [r for r in conformance.RULES if r not in conformance.TIMED]
    assert conformance.parse_rules('sign,deadline', untimed=True) == ['sign']
    with pytest.raises(ConfigError, match='--untimed: leaves no rule'):
        conformance.parse_rules('deadline,realtime', untimed=True)
    verdicts = [conformance.Verdict('deadline', False, 'slowest answer 812.0 ms'),
                conformance.Verdict('realtime', True, 'kept up'),
                conformance.Verdict('sign', False, 'puts 1 J in')]
    result = conformance.CheckResult('my_law', None, verdicts, None, (9.85, 2))
    lines = result.text().splitlines()
    load = 'load average 9.85 on 2 cores'
    assert lines[1].startswith('FAIL  deadline ') and lines[1].endswith(f' ({load})')
    assert lines[2] == (f'      slowest answer 812.0 ms; a timed rule measures wall time '
                        f'({load}): run it again on a quieter machine, or check the untimed '
                        'rules only with --untimed')
    assert lines[3].startswith('PASS  realtime ') and lines[3].endswith(f' ({load})')
    assert lines[4] == '      kept up'
    assert lines[5].startswith('FAIL  sign ') and 'load average' not in lines[5]
    assert lines[6] == '      puts 1 J in'
    rules = result.report()['rules']
    assert [(r.get('load_average'), r.get('cores')) for r in rules] == [
        (9.85, 2), (9.85, 2), (None, None)]
    assert rules[0]['detail'] == lines[2].strip()


@pytest.mark.e2e
def test_the_template_passes_every_rule_not_judged_on_wall_time(tmp_path, monkeypatch, capfd):
    # Whether a node answers within 0.5 s, or keeps the 1 kHz period, is the loaded
    # machine's as much as the node's: those verdicts are timing, not asserted on a live run
    # here (their evaluation is, above, on records; the broken controllers fail them).
    from suspension_sim.app.cli import main

    rules = [rule for rule in conformance.RULES if rule not in conformance.TIMED]
    assert rules == ['stamps', 'once', 'finite', 'sign', 'mode-switch', 'sigint']
    monkeypatch.setenv('PYTHONPATH', os.pathsep.join(
        [str(EXAMPLE), *filter(None, [os.environ.get('PYTHONPATH')])]))
    status = main(['check-controller', '--controller-cmd',
                   f'{sys.executable} -m external_controller.skyhook', '--untimed',
                   '--log-dir', str(tmp_path)])
    out = capfd.readouterr().out
    assert status == 0, out
    assert '(node my_skyhook)' in out
    assert [line.split()[1] for line in out.splitlines() if line.startswith('PASS')] == rules
    assert f'{len(rules)} rules: {len(rules)} passed, 0 failed' in out
