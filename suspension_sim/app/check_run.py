"""
``suspension check-controller``: start a user's controller, probe it, judge every rule.

The controller is started by its command as ``suspension graph --controller-cmd`` starts it
(:func:`~suspension_sim.app.external.parse_external` checks the command), in a ROS domain
of its own (:func:`~suspension_msgs_py.ros.domains.isolate_run`); the probe
(:mod:`suspension_sim.app.probe`) serves it the stretches the rules need, and
:mod:`suspension_sim.app.conformance` judges what was recorded.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import tempfile
from typing import Sequence

from suspension_msgs_py.ros.domains import isolate_run
from suspension_sim.app import probe as probes
from suspension_sim.app.conformance import (AGAIN_STEPS, check_deadline, check_finite,
                                            check_mode_switch, check_once, check_realtime,
                                            check_sigint, check_sign, check_stamps,
                                            CheckResult, KNOWN_STATE, LOCKSTEP_STEPS,
                                            machine_load, REALTIME_STEPS, REOFFERS, RULES,
                                            SIGN_STEPS, Verdict)
from suspension_sim.app.external import parse_external
from suspension_sim.roads import ZeroRoad
from suspension_sim.scenario import load_scenario


def check_controller(command: str, rules: Sequence[str] | None = None,
                     log_dir: str | os.PathLike | None = None,
                     startup_timeout: float = 30.0) -> CheckResult:
    """
    Run the rules on the controller started by ``command``; ConfigError for a bad command.

    Logs go to ``log_dir`` (kept), else to a temporary folder kept only when a rule fails.
    """
    controller = parse_external('external', command)
    rules = list(rules or RULES)
    isolate_run()
    temporary = log_dir is None
    logs = Path(tempfile.mkdtemp(prefix='suspension-check-') if temporary else log_dir)
    logs.mkdir(parents=True, exist_ok=True)
    bump = load_scenario('bump').road
    verdicts: dict[str, Verdict] = {}
    node = None

    def session(name: str):
        return probes.Session(controller, logs / f'{name}.log', startup_timeout)

    def failed_start(which: Sequence[str], started) -> None:
        tail = started.process.tail(5).replace('\n', ' | ')
        for rule in which:
            verdicts[rule] = Verdict(rule, False, f'{started.error}'
                                     + (f'; its log ends: {tail}' if tail else ''))

    main_rules = [r for r in rules if r in ('stamps', 'once', 'finite', 'deadline',
                                            'realtime', 'mode-switch', 'sigint')]
    stretches = {}
    if main_rules:
        s = session('main')
        try:
            if not s.start():
                failed_start(main_rules, s)
            else:
                if set(main_rules) & {'stamps', 'once', 'finite', 'deadline', 'mode-switch'}:
                    stretches['lockstep'] = s.lockstep('lockstep', bump, LOCKSTEP_STEPS, REOFFERS)
                if set(main_rules) & {'realtime', 'mode-switch'}:
                    stretches['realtime'] = s.realtime('realtime', bump, REALTIME_STEPS)
                if 'mode-switch' in main_rules:
                    stretches['again'] = s.lockstep('lockstep again', bump, AGAIN_STEPS)
                stop = s.interrupt()
                if 'sigint' in main_rules:
                    verdicts['sigint'] = check_sigint(stop)
        finally:
            node = node or s.watch.found
            s.close()
    if 'once' in rules and 'once' not in verdicts:
        s = session('reference')
        try:
            if s.start():
                stretches['reference'] = s.lockstep('reference', bump, LOCKSTEP_STEPS)
            else:
                failed_start(['once'], s)
        finally:
            node = node or s.watch.found
            s.close()
    if 'sign' in rules:
        s = session('sign')
        try:
            if s.start():
                stretches['sign'] = s.lockstep('sign', ZeroRoad(), SIGN_STEPS,
                                               state=KNOWN_STATE)
                step = s.params.step
            else:
                failed_start(['sign'], s)
        finally:
            node = node or s.watch.found
            s.close()
    judge = {
        'stamps': lambda: check_stamps(stretches['lockstep']),
        'once': lambda: check_once(stretches['lockstep'], stretches['reference']),
        'finite': lambda: check_finite(list(stretches.values())),
        'sign': lambda: check_sign(stretches['sign'], step),
        'deadline': lambda: check_deadline(stretches['lockstep']),
        'realtime': lambda: check_realtime(stretches['realtime']),
        'mode-switch': lambda: check_mode_switch(stretches['lockstep'], stretches['realtime'],
                                                 stretches['again']),
    }
    for rule in rules:
        if rule not in verdicts:
            verdicts[rule] = judge[rule]()
    result = CheckResult(command, node, [verdicts[r] for r in rules], logs, machine_load())
    if temporary and result.ok:
        shutil.rmtree(logs, ignore_errors=True)
        result.log_dir = None
    return result
