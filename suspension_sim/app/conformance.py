"""
The rules of ``suspension check-controller``: does a controller node keep the contract.

Each rule of :data:`RULES` is checked on what the probe (:mod:`suspension_sim.app.probe`)
recorded while it served the controller, started with ``--controller-cmd`` as the graph
starts it. Three starts of the controller at most, each from a fresh process:

- **main**: 0.3 s of the bump in lockstep, sample 0 offered three times and sample 150
  twice (a plant re-offers a sample whose answer it has not seen); then a new run from
  t = 0 in real time (a sample every 1 ms of wall time, the latest answer held, 0.5 s);
  then a new lockstep run from t = 0 (0.1 s); then SIGINT.
- **reference**: the same 0.3 s of the bump without re-offers: a controller that steps
  once per sample answers it bit for bit as in the main start.
- **sign**: 0.2 s on a flat road from the car at rest but the body moving up at 0.2 m/s.

The evaluation is plain Python over the records (no ROS), so it is tested on records made
by hand as well as on deliberately broken controllers (``tests/test_check_controller.py``).
:mod:`suspension_sim.app.check_run` starts the controller and runs the probe.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import math
import os
from pathlib import Path
import struct
from typing import Any, Callable, Sequence

import numpy as np
from suspension_msgs_py.config import ConfigError
from suspension_sim.app.processes import STOP_WAIT
from suspension_sim.supervisor import SupervisorSettings

RULES = {
    'stamps': 'answers every sample with the stamp of the state it answers',
    'once': 'steps once per sample, whatever is re-offered',
    'finite': 'no NaN or inf force',
    'sign': 'pushes the body against its motion (a positive force pushes the body up and the '
            'wheel down)',
    'deadline': "answers each lockstep sample within the plant's command_timeout",
    'realtime': 'keeps up with the 1 kHz real-time period',
    'mode-switch': 'serves a new run from t = 0 in real time, then one in lockstep',
    'sigint': 'stops on SIGINT with exit status 0',
}
#: The rules whose verdict is a measurement of wall time (the machine's load shows in it).
TIMED = ('deadline', 'realtime')
LOCKSTEP_STEPS = 300        # 0.3 s of the bump: the bump (0.2 s) and the body's answer
REOFFERS = {0: 2, 150: 1}   # sample: offers more after its first answer
REALTIME_STEPS = 500        # 0.5 s of wall time at 1 kHz
AGAIN_STEPS = 100
SIGN_STEPS = 200
KNOWN_STATE = (0.0, 0.2, 0.0, 0.0)  # x_c, x_c', x_w, x_w' (m, m/s): the body moving up
# steps: the held answer may lag the newest sample by this much (median). A controller slower
# than the period falls behind without bound (hundreds of steps in 0.5 s); one that answers
# the latest state lags a few, more on a loaded machine. One that answers every queued state
# keeps up only where the machine has the time for each.
REALTIME_MEDIAN_AGE = 50
# s wall without an answer before the probe offers a sample again: a state or its answer
# lost in transport would otherwise end the stretch (the deadline rule still counts the time).
RESEND_AFTER = 1.0
COMMAND_TIMEOUT = SupervisorSettings().command_timeout  # s wall: the plant goes passive after


@dataclass
class Verdict:
    """One rule's outcome: passed or not, and what was seen."""

    rule: str
    passed: bool
    detail: str


#: The option that leaves the timed rules out, named where one fails.
UNTIMED_OPTION = '--untimed'


def parse_rules(text: str | None, untimed: bool = False) -> list[str]:
    """
    Return the rules asked for (comma-separated; None: all), refusing unknown ones.

    ``untimed`` leaves out the :data:`TIMED` rules (a verdict of the machine's load as much
    as of the controller's).
    """
    if text is None:
        asked = list(RULES)
    else:
        asked = [name.strip() for name in text.split(',') if name.strip()]
        unknown = [name for name in asked if name not in RULES]
        if unknown or not asked:
            raise ConfigError(f"--rules: unknown rule {', '.join(unknown) or '(none given)'!r}"
                              f" (rules: {', '.join(RULES)})")
    chosen = [name for name in RULES if name in asked and not (untimed and name in TIMED)]
    if not chosen:
        raise ConfigError(f'{UNTIMED_OPTION}: leaves no rule of --rules {text} (the timed '
                          f"rules are {', '.join(TIMED)})")
    return chosen


def machine_load() -> tuple[float, int] | None:
    """Return the 1-minute load average and the cores, None where the system has none."""
    try:
        return os.getloadavg()[0], os.cpu_count() or 1
    except (AttributeError, OSError):
        return None


# -- evaluation (no ROS) -----------------------------------------------------------------
def _same(a: float, b: float) -> bool:
    return struct.pack('<d', a) == struct.pack('<d', b)


def _valid(stretch, answer) -> bool:
    return stretch.offered_at.get(answer.ns, math.inf) <= answer.at


def _foreign(stretch) -> list:
    """
    Return the answers whose stamp was no sample offered (yet) when they arrived.

    Not those before the first offer: the plant takes no command before it starts. After a
    run on the same controller, not those before its first answer to this run: sent before
    it saw the new time line (a real-time node answers the latest state it has).
    """
    start = stretch.offers[0].at if stretch.offers else math.inf
    if stretch.follows:
        start = min([a.at for a in stretch.answers if _valid(stretch, a)], default=start)
    return [a for a in stretch.answers if a.at > start and not _valid(stretch, a)]


def _unanswered(stretch) -> list[int]:
    first = stretch.first_answers()
    return sorted({o.k for o in stretch.offers if o.ns not in first})


def check_stamps(stretch) -> Verdict:
    foreign = _foreign(stretch)
    if foreign:
        return Verdict('stamps', False, f'{len(foreign)} answers stamped for no sample '
                       f'offered, the first {foreign[0].ns} ns; stamp each force with '
                       'header.stamp of the state it answers')
    if stretch.error:
        return Verdict('stamps', False, stretch.error)
    missing = _unanswered(stretch)
    if missing:
        return Verdict('stamps', False, f'{len(missing)} samples never answered, the first '
                       f'sample {missing[0]}')
    return Verdict('stamps', True, f'{len(stretch.offered_at)} samples, each answered with its '
                   'stamp' + _resent(stretch))


def check_once(stretch, reference) -> Verdict:
    if stretch.error or reference.error:
        return Verdict('once', False, f'not shown: {stretch.error or reference.error}')
    first = stretch.first_answers()
    for answer in stretch.answers:
        mine = first.get(answer.ns)
        if mine is not None and answer.at >= mine.at and not _same(answer.force, mine.force):
            k = answer.ns // stretch.step_ns
            return Verdict('once', False, f'sample {k} re-offered was answered {answer.force!r} '
                           f'N, first {mine.force!r} N: the law stepped again; answer a '
                           'stamp seen before with the force sent for it')
    expected = reference.first_answers()
    for ns in sorted(expected):
        if ns not in first or not _same(first[ns].force, expected[ns].force):
            k = ns // stretch.step_ns
            got = first[ns].force if ns in first else None
            return Verdict('once', False, f'from sample {k} on the answers differ from a run '
                           f'without re-offers ({got!r} N against {expected[ns].force!r} N): '
                           "a re-offer changed the law's state")
    again = sum(o.again for o in stretch.offers)
    return Verdict('once', True, f'{again} re-offers answered as the first offer was; the '
                   f'{len(expected)} answers equal, bit for bit, a run without re-offers'
                   + _resent(stretch, reference))


def _resent(*stretches) -> str:
    """Say how many samples went again unanswered for RESEND_AFTER s (lost, or stalled)."""
    resent = sum(o.resent for stretch in stretches for o in stretch.offers)
    return (f' ({resent} offered again after {RESEND_AFTER:g} s without an answer: the state '
            'or the answer lost, or the process stalled)' if resent else '')


def check_finite(stretches: Sequence) -> Verdict:
    bad = [(s.name, a) for s in stretches for a in s.answers if not math.isfinite(a.force)]
    if bad:
        name, answer = bad[0]
        return Verdict('finite', False, f'{len(bad)} non-finite forces, the first {answer.force} '
                       f'stamped {answer.ns} ns ({name}); the plant applies the passive force '
                       'instead')
    count = sum(len(s.answers) for s in stretches)
    return Verdict('finite', True, f'{count} answers, all finite')


def check_sign(stretch, step: float) -> Verdict:
    first = stretch.first_answers()
    if stretch.error:
        return Verdict('sign', False, f'not shown: {stretch.error}')
    velocity = {o.ns: o.body_velocity for o in stretch.offers}
    forces = [first[ns].force for ns in sorted(first)]
    work = sum(first[ns].force * velocity[ns] * step for ns in sorted(first)
               if math.isfinite(first[ns].force))
    start = f'{forces[0]:+.4g} N at the start' if forces else 'no answer'
    if not any(forces):
        return Verdict('sign', False, 'no force at all on a body moving up at '
                       f'{KNOWN_STATE[1]:g} m/s: the sign is not shown')
    if work < 0.0:
        return Verdict('sign', True, f'takes {-work:.4g} J out of the body moving up at '
                       f'{KNOWN_STATE[1]:g} m/s over {SIGN_STEPS * step:g} s ({start})')
    return Verdict('sign', False, f'puts {work:.4g} J into the body moving up at '
                   f'{KNOWN_STATE[1]:g} m/s over {SIGN_STEPS * step:g} s ({start}): is the sign '
                   'reversed? A positive force pushes the body up and the wheel down')


def _latencies(stretch) -> list[float]:
    first = stretch.first_answers()
    return [first[ns].at - at for ns, at in stretch.offered_at.items() if ns and ns in first]


def check_deadline(stretch) -> Verdict:
    latency = _latencies(stretch)
    if not latency:
        return Verdict('deadline', False, f'not shown: {stretch.error or "no answers"}')
    worst = max(latency)
    median = float(np.median(latency))
    text = (f'slowest answer {worst * 1e3:.1f} ms, median {median * 1e3:.2f} ms '
            f'(command_timeout {COMMAND_TIMEOUT * 1e3:g} ms)')
    if worst > COMMAND_TIMEOUT:
        return Verdict('deadline', False, f'{text}: the plant would have gone passive (wall '
                       'time, as the plant measures it: on a loaded machine, run it again)')
    if stretch.error:
        return Verdict('deadline', False, stretch.error)
    return Verdict('deadline', True, text)


def realtime_measures(stretch) -> dict[str, float]:
    """
    Return the held answer's age at each offer (steps behind the newest sample) and the silences.

    ``median_age`` and ``p99_age`` over the offers after the first answer; ``silence`` the
    longest wall time (s) without a usable answer, from the first offer on.
    """
    answers = sorted((a for a in stretch.answers if _valid(stretch, a)), key=lambda a: a.at)
    ages, newest, i = [], None, 0
    for offer in stretch.offers:
        while i < len(answers) and answers[i].at <= offer.at:
            newest = answers[i].ns // stretch.step_ns
            i += 1
        if newest is not None:
            ages.append(offer.k - newest)
    times = ([stretch.offers[0].at] if stretch.offers else []) + [a.at for a in answers]
    end = stretch.offers[-1].at if stretch.offers else 0.0
    gaps = np.diff(times + [max(end, times[-1])]) if times else np.array([math.inf])
    return {'median_age': float(np.median(ages)) if ages else math.inf,
            'p99_age': float(np.percentile(ages, 99)) if ages else math.inf,
            'silence': float(gaps.max()) if len(gaps) else math.inf,
            'answers': len(answers), 'samples': len(stretch.offers)}


def check_realtime(stretch) -> Verdict:
    if stretch.error:
        return Verdict('realtime', False, stretch.error)
    foreign = _foreign(stretch)
    m = realtime_measures(stretch)
    text = (f"{m['answers']} answers to {m['samples']} samples; the held answer "
            f"{m['median_age']:g} steps behind the newest sample (median), "
            f"{m['p99_age']:g} (99th percentile); longest silence {m['silence'] * 1e3:.1f} ms")
    if foreign:
        return Verdict('realtime', False, f'{len(foreign)} answers stamped for no sample '
                       f'offered in this run, the first {foreign[0].ns} ns')
    if m['silence'] > COMMAND_TIMEOUT:
        return Verdict('realtime', False, f'{text}: silent longer than command_timeout '
                       f'{COMMAND_TIMEOUT * 1e3:g} ms, the plant would have gone passive')
    if m['median_age'] > REALTIME_MEDIAN_AGE:
        return Verdict('realtime', False, f'{text}: falls behind the 1 kHz period (more than '
                       f'{REALTIME_MEDIAN_AGE} steps); in real time take each state within a '
                       'step, or answer only the latest (on a loaded machine, run it again)')
    return Verdict('realtime', True, text)


def check_mode_switch(first, realtime, again) -> Verdict:
    for stretch, what in ((realtime, 'the real-time run after the lockstep one'),
                          (again, 'the lockstep run after the real-time one')):
        foreign = _foreign(stretch)
        if foreign:
            return Verdict('mode-switch', False, f'{what}: {len(foreign)} answers stamped for '
                           f'no sample of this run (the first {foreign[0].ns} ns); a new run '
                           'starts again at t = 0')
        if stretch.error:
            return Verdict('mode-switch', False, f'{what}: {stretch.error}; a new run starts '
                           'again at t = 0')
    missing = _unanswered(again)
    if missing:
        return Verdict('mode-switch', False, f'the lockstep run after the real-time one: '
                       f'sample {missing[0]} never answered')
    return Verdict('mode-switch', True, f'{len(first.offered_at)} lockstep samples, then '
                   f'{len(realtime.offered_at)} in real time from t = 0, then '
                   f'{len(again.offered_at)} in lockstep from t = 0: every answer of its run')


def check_sigint(stop) -> Verdict:
    if stop is None:
        return Verdict('sigint', False, 'not shown: the controller was not running')
    if stop.signal == 'SIGINT' and stop.returncode == 0:
        return Verdict('sigint', True, f'exit status 0, {stop.seconds:.2f} s after SIGINT')
    if stop.signal != 'SIGINT':
        return Verdict('sigint', False, f'still running {STOP_WAIT:g} s after SIGINT; '
                       f'stopped with {stop.signal} (status {stop.returncode})')
    return Verdict('sigint', False, f'exit status {stop.returncode} on SIGINT (0 expected: '
                   'catch KeyboardInterrupt and ExternalShutdownException around spin)')


# -- running -----------------------------------------------------------------------------
@dataclass
class CheckResult:
    """Every verdict, the controller's node name, and where its logs are."""

    command: str
    node: str | None
    verdicts: list[Verdict]
    log_dir: Path | None
    load: tuple[float, int] | None = None   # (1-minute load average, cores) after the rules

    @property
    def ok(self) -> bool:
        return all(v.passed for v in self.verdicts)

    def report(self) -> dict[str, Any]:
        return {'command': self.command, 'node': self.node, 'ok': self.ok,
                'log_dir': str(self.log_dir) if self.log_dir else None,
                'rules': [{'rule': v.rule, 'passed': v.passed, 'detail': self._detail(v),
                           'what': RULES[v.rule],
                           **({'load_average': self.load[0], 'cores': self.load[1]}
                              if v.rule in TIMED and self.load else {})}
                          for v in self.verdicts]}

    def _load_text(self) -> str:
        return ('load average unknown' if self.load is None else
                f'load average {self.load[0]:.2f} on {self.load[1]} cores')

    def _detail(self, verdict: Verdict) -> str:
        if verdict.rule not in TIMED or verdict.passed:
            return verdict.detail
        # A newcomer reads exit 1 as a broken controller: say how to tell the load apart.
        return (f'{verdict.detail}; a timed rule measures wall time ({self._load_text()}): '
                f'run it again on a quieter machine, or check the untimed rules only with '
                f'{UNTIMED_OPTION}')

    def text(self) -> str:
        node = f' (node {self.node})' if self.node else ''
        lines = [f'check-controller: {self.command}{node}']
        for verdict in self.verdicts:
            load = f' ({self._load_text()})' if verdict.rule in TIMED else ''
            lines.append(f"{'PASS' if verdict.passed else 'FAIL'}  {verdict.rule:<11} "
                         f'{RULES[verdict.rule]}{load}')
            lines.append(f'      {self._detail(verdict)}')
        failed = sum(not v.passed for v in self.verdicts)
        lines.append(f'{len(self.verdicts)} rules: {len(self.verdicts) - failed} passed, '
                     f'{failed} failed')
        if self.log_dir:
            lines.append(f"the controller's logs: {self.log_dir}")
        return '\n'.join(lines)


# -- the command line --------------------------------------------------------------------
def add_parser(commands: Any, handler: Callable[[argparse.Namespace], int]
               ) -> argparse.ArgumentParser:
    """Register ``suspension check-controller`` on the CLI's subcommands, run by ``handler``."""
    check = commands.add_parser(
        'check-controller', help="check a controller node of your own against the plant's "
                                 'contract, rule by rule (exit 1 if one fails)')
    check.add_argument('--controller-cmd', required=True, metavar="'CMD ...'",
                       help='the command that starts your controller node (as for graph)')
    check.add_argument('--rules', default=None, metavar='RULE[,RULE]',
                       help=f"only these rules (default: all): {', '.join(RULES)}")
    check.add_argument(UNTIMED_OPTION, action='store_true',
                       help=f"leave out the timed rules ({', '.join(TIMED)}), which measure "
                            'wall time and fail on a loaded machine')
    check.add_argument('--log-dir', default=None, metavar='DIR',
                       help="keep the controller's logs here (default: a temporary folder, "
                            'kept when a rule fails)')
    check.add_argument('--startup-timeout', type=float, default=30.0, metavar='SECONDS',
                       help='wall time for the controller to match the topics (default: 30)')
    check.add_argument('--json', action='store_true', help='print the verdicts as JSON')
    check.set_defaults(handler=handler)
    return check
