"""
What a graph run produced: the run's record, its scores and how its processes went.

:func:`collect_result` turns what the supervisor's monitor node collected into a
:class:`GraphResult`: the states scored like ``suspension simulate`` (the window's scores and
the whole run's, with the testbed limits' verdict), their coverage of the run's steps, the
plant's ``finished`` event and each node process's end.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import shlex
from typing import Any, Mapping

import numpy as np
from suspension_msgs_py import timebase
from suspension_sim.app.monitor import Monitor
from suspension_sim.app.processes import NodeProcess
from suspension_sim.evaluation.analysis import load_run
from suspension_sim.evaluation.bag_stream import NotStreamable
from suspension_sim.evaluation.coverage import coverage
from suspension_sim.evaluation.criteria import (constraints, describe_broken, is_random,
                                                load_criteria, whole_run_verdict)
from suspension_sim.evaluation.model_scores import model_scores
from suspension_sim.evaluation.nonfinite import diagnose
from suspension_sim.evaluation.record import REQUIRED_CHANNELS, RunRecord
from suspension_sim.evaluation.scores import score_result
from suspension_sim.models.quarter_car import QuarterCarModel
from suspension_sim.models.registry import load_model_params, model_class
from suspension_sim.params import load_plant


# -- result ------------------------------------------------------------------------------
@dataclass
class GraphResult:
    """
    What a graph run produced: the run's record and how its processes went.

    ``record`` holds the plant's states (one sample per step), the events and the scores
    over the scoring window; ``finished`` the details of the plant's ``finished`` event
    (None if it never came); ``exit_codes`` each node's status (negative: killed by that
    signal; None: never started); ``stopped_with`` the last signal a node was sent. Of
    ``wall_seconds`` (processes started to all stopped), ``startup_seconds`` passed before
    the first state and ``loop_seconds`` between the first and the last;
    ``steps_per_second`` is the loop's rate.
    """

    record: RunRecord
    mode: str
    duration: float
    finished: dict | None
    exit_codes: dict[str, int | None]
    stopped_with: dict[str, str | None]
    pids: dict[str, int | None]
    wall_seconds: float
    steps_per_second: float
    startup_seconds: float | None = None
    loop_seconds: float = 0.0
    timed_out: bool = False
    interrupted: bool = False
    log_dir: Path | None = None
    notes: list[str] = field(default_factory=list)
    namespace: str = ''         # the ROS namespace of every node of the run ('' = root)

    @property
    def failed_nodes(self) -> list[str]:
        return [name for name, code in self.exit_codes.items() if code != 0]

    @property
    def ok(self) -> bool:
        """Tell whether the plant finished, every node exited 0, no timeout, nothing foreign."""
        return (self.finished is not None and not self.timed_out and not self.interrupted
                and not self.failed_nodes and not self.untrusted
                and not self.record.meta.get('diverged'))

    @property
    def recorder_complete(self) -> bool | None:
        """Whether the recorder got every message (:func:`recorder_complete`)."""
        return recorder_complete(self.record.events)

    @property
    def untrusted(self) -> list[str]:
        """Why the plant's inputs were not the run's own: stale or foreign commands, extras."""
        return untrusted_inputs(self.finished or {})

    def report(self) -> dict[str, Any]:
        """Return a JSON-ready summary."""
        record = self.record
        return {
            'scenario': record.scenario, 'controller': record.controller, 'mode': self.mode,
            'mass': record.mass, 'duration': self.duration,
            'score_window': list(record.window), 'steps': max(record.meta['samples'] - 1, 0),
            'scores': record.scores, 'finished': self.finished, 'events': record.events,
            'exit_codes': self.exit_codes, 'wall_seconds': round(self.wall_seconds, 3),
            'steps_per_second': round(self.steps_per_second, 1),
            'startup_seconds': (None if self.startup_seconds is None
                                else round(self.startup_seconds, 3)),
            'loop_seconds': round(self.loop_seconds, 3),
            'timed_out': self.timed_out, 'untrusted': self.untrusted, 'ok': self.ok,
            'states': (record.meta['coverage'].describe() if 'coverage' in record.meta
                       else None), 'counts': record.counts,
            'log_dir': str(self.log_dir) if self.log_dir else None,
            'namespace': self.namespace, 'whole_run': record.meta.get('whole_run'),
        }


def recorder_complete(events: list[dict]) -> bool | None:
    """
    Whether the recorder's summary reports every message: no gap, none missing at the end.

    None when the events hold no ``recorder_summary`` (a run without a recorder, or one
    whose recorder never said).
    """
    summary = next((e for e in events if e['kind'] == 'recorder_summary'), None)
    if summary is None:
        return None
    return int(summary.get('gaps', 1)) == 0 and int(summary.get('missing_tail', 1)) == 0


def untrusted_inputs(finished: Mapping[str, Any]) -> list[str]:
    """Return the counts of a ``finished`` event that show inputs from outside the run, as text."""
    reasons = [f'{key} {finished[key]}' for key in ('stale_commands', 'foreign_commands')
               if int(finished.get(key, 0))]
    reasons += [f'{key} {finished[key]}' for key in ('command_publishers', 'road_publishers')
                if int(finished.get(key, 0)) > 1]
    return reasons


def _typed(value: str) -> Any:
    for kind in (int, float):
        try:
            return kind(value)
        except ValueError:
            pass
    return value


def _score_model(record: RunRecord, name: str) -> None:
    """Score a run of model ``name`` (not the quarter car) with its own scores."""
    bad = [(int(np.argmin(np.isfinite(values))), channel)
           for channel, values in record.channels.items() if not np.isfinite(values).all()]
    record.meta['diverged'] = None if not bad else (
        f'the run went non-finite at t = {record.t[min(bad)[0]]:.6g} s ({min(bad)[1]})')
    if record.window_mask().any() and not bad:
        model = model_class(name)
        record.scores = model_scores(record, model, load_model_params(name))


def collect_result(plan, processes: Mapping[str, NodeProcess], monitor: Monitor,
                   started_at: float, wall: float, timed_out: bool, interrupted: bool,
                   notes: list[str], run_dir: Path) -> GraphResult:
    """Return the result of the run of ``plan`` (its GraphPlan) from what ``monitor`` kept."""
    started = monitor.event('started')
    steps_run = int(started['steps']) if started and 'steps' in started else None
    if monitor.summary is not None:
        record, covered = _summarised(plan, monitor, steps_run)
    else:
        states = monitor.state_arrays()
        t = states.pop('t')
        # A model's record has the model's channels (the quarter car's: the contract's).
        model = '' if plan.model == QuarterCarModel.NAME else plan.model
        record = RunRecord(plan.scenario.name, plan.controller, plan.mass_text, t, states,
                           plan.window, 'graph', events=list(monitor.events), model=model)
        if model:
            _score_model(record, model)
        else:
            # States gone non-finite: no scores of NaN and inf from an ok run (status 1).
            record.meta['diverged'] = diagnose(t, states, load_plant(), plan.controller)
            if record.window_mask().any() and not record.meta['diverged']:
                record.scores = score_result(record)
        covered = coverage(np.round(t * timebase.NS_PER_S).astype(np.int64),
                           timebase.seconds_to_ns(plan.step), steps_run)
        record.meta['samples'] = record.samples
    record.counts.update(expected_samples=covered.expected, missing_samples=covered.missing,
                         gaps=covered.gaps)
    record.meta['coverage'] = covered
    finished = monitor.event('finished')
    if finished is not None:
        finished = {k: _typed(v) if isinstance(v, str) else v for k, v in finished.items()
                    if k not in ('node', 'kind', 'level')}
    if (finished is not None and 'saturated' in finished and not record.meta['diverged']
            and plan.model == QuarterCarModel.NAME):
        states = _whole_run_states(record, plan)
        if states is not None:
            _judge_whole_run(record, states, plan, int(finished['saturated']))
    # For the advice on a broken limit: an external controller's command ('' if started
    # by the user), None for a built-in law.
    record.meta['controller_cmd'] = (None if plan.external is None else
                                     shlex.join(plan.external.command))
    steps = record.meta['samples'] - 1
    loop = monitor.last_at - monitor.first_at if monitor.count else 0.0
    rate = steps / loop if steps > 0 and loop > 0 else 0.0
    return GraphResult(
        record=record, mode=plan.mode, duration=plan.duration, finished=finished,
        exit_codes={n: p.returncode for n, p in processes.items()},
        stopped_with={n: p.stopped_with for n, p in processes.items()},
        pids={n: p.pid for n, p in processes.items()}, wall_seconds=wall,
        steps_per_second=rate, loop_seconds=loop,
        startup_seconds=None if monitor.first_at is None else monitor.first_at - started_at,
        timed_out=timed_out, interrupted=interrupted,
        log_dir=run_dir, notes=notes, namespace=plan.namespace)


def _summarised(plan, monitor: Monitor, steps: int | None):
    """Return the record (scores, no samples) and coverage of a run whose states were folded."""
    summary = monitor.finish_summary()
    empty = np.empty(0)
    record = RunRecord(plan.scenario.name, plan.controller, plan.mass_text, empty,
                       {name: empty for name in REQUIRED_CHANNELS}, plan.window, 'graph',
                       events=list(monitor.events))
    record.meta['diverged'] = (None if summary.non_finite is None
                               else diagnose(*summary.non_finite, load_plant(),
                                             plan.controller))
    if summary.inside and not record.meta['diverged']:
        record.scores = {name: float(value) for name, value in summary.scores.scores().items()}
    record.meta['samples'] = summary.samples
    try:
        covered = summary.gaps.coverage(steps)
    except NotStreamable:       # stamps beyond the plant's last step: counted as they are
        covered = summary.gaps.coverage(None)
    return record, covered


def _whole_run_states(record: RunRecord, plan) -> RunRecord | None:
    """
    Return a record of every state of the run, for the whole-run verdict; None if none.

    The record itself when the monitor kept the states; when it folded them (bounded
    memory), the recorded bag's, read once at the end; without a bag, None (the verdict
    then needs ``--bag``, and the report says so).
    """
    if record.samples >= 2:
        return record
    if record.meta['samples'] < 2:
        return None
    if plan.bag is None:
        record.meta['whole_run_note'] = ('whole run: no verdict on the testbed limits (the '
                                         'states were not kept, to bound memory, and no bag '
                                         'was recorded: add --bag to have it)')
        return None
    try:
        return load_run(plan.bag)
    except (OSError, ValueError) as exc:     # a damaged bag: the verdict is left out
        record.meta['whole_run_note'] = f'whole-run verdict left out: {exc}'
        return None


def _judge_whole_run(record: RunRecord, states: RunRecord, plan, saturated_steps: int) -> None:
    """Put the whole run's scores and the testbed limits' verdict, as simulate's, in meta."""
    plant, criteria = load_plant(), load_criteria()
    random_road = is_random(plan.scenario.road_spec.get('kind', ''))
    states.counts['saturated_steps'] = saturated_steps
    record.counts['saturated_steps'] = saturated_steps
    whole = whole_run_verdict(states, plant, criteria, random_road)
    record.meta['whole_run'] = whole
    if whole['limits_broken']:
        record.meta['limits_broken'] = describe_broken(
            whole, constraints(whole, random_road, criteria), random_road, criteria)
