"""
Who wins and who loses, on every score, with the numbers: the verdicts of each road.

:func:`versus` compares two runs' scores; :func:`ranking` orders runs on each score. The
report prints them (:func:`verdict_section`), and the tests assert them: a verdict the
report states is one the scores in the same report give.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.report.runs import run_labels
from suspension_sim.evaluation.scores import ACTUATOR_SCORES, SCORES

#: Scores the verdicts judge (lower is better on each), in the order they are stated:
#: comfort, travel, road holding.
VERDICT_SCORES = ('acc_rms', 'acc_peak', 'acc_wk_rms', 'defl_max', 'fdyn_rms', 'fdyn_max')
#: Labels of the verdict scores (``acc_peak`` is ``max(|acc_max|, |acc_min|)``).
VERDICT_LABELS = {'acc_rms': 'rms body acceleration', 'acc_peak': 'peak |body acceleration|',
                  'acc_wk_rms': 'Wk-weighted rms acceleration',
                  'defl_max': 'peak suspension travel', 'fdyn_rms': 'rms dynamic tire load',
                  'fdyn_max': 'peak dynamic tire load'}
#: Relative changes smaller than this are called "the same" (the scores' own precision is far
#: finer; this is what a reader would call a difference).
SAME = 0.01


def value(scores: Mapping[str, float], name: str) -> float:
    """Give a verdict score of a run; ``acc_peak`` is derived from ``acc_max`` and ``acc_min``."""
    if name == 'acc_peak':
        return max(abs(float(scores['acc_max'])), abs(float(scores['acc_min'])))
    return float(scores[name])


def change(scores: Mapping[str, float], reference: Mapping[str, float], name: str) -> float:
    """Relative change ``value / reference - 1`` of a score (positive: worse); NaN if unknown."""
    try:
        mine, theirs = value(scores, name), value(reference, name)
    except KeyError:
        return math.nan
    return mine / theirs - 1.0 if theirs else math.nan


def versus(scores: Mapping[str, float], reference: Mapping[str, float],
           names: Sequence[str] = VERDICT_SCORES) -> dict[str, str]:
    """``'better'``, ``'worse'`` or ``'same'`` (within :data:`SAME`) on each score."""
    out = {}
    for name in names:
        delta = change(scores, reference, name)
        if math.isfinite(delta):
            out[name] = 'same' if abs(delta) < SAME else 'worse' if delta > 0 else 'better'
    return out


def ranking(scores: Mapping[str, Mapping[str, float]],
            names: Sequence[str] = VERDICT_SCORES) -> dict[str, list[str]]:
    """Order the controllers from best (lowest) to worst on each score every run has."""
    known = [name for name in names
             if all(math.isfinite(_known(run, name)) for run in scores.values())]
    return {name: sorted(scores, key=lambda c: value(scores[c], name)) for name in known}


def _known(scores: Mapping[str, float], name: str) -> float:
    try:
        return value(scores, name)
    except KeyError:
        return math.nan


def _number(name: str, x: float) -> str:
    unit = SCORES.get('acc_max' if name == 'acc_peak' else name, ('', ''))[0]
    digits = {'m/s^2': 3, 'm': 5, 'N': 1, 'W': 1, 'J': 1}.get(unit, 3)
    return f'{x:.{digits}f} {unit}'


def _sentence(label: str, scores, passive, name_of) -> str:
    """One controller against passive: what it gains, what it costs, with the numbers."""
    verdict = versus(scores, passive)
    parts = {'better': [], 'worse': [], 'same': []}
    for name, word in verdict.items():
        delta = change(scores, passive, name)
        parts[word].append(f'{VERDICT_LABELS[name]} {100 * delta:+.0f} % '
                           f'({_number(name, value(scores, name))} against '
                           f'{_number(name, value(passive, name))})')
    text = f'**{label}** against {name_of}: '
    text += ('better on ' + '; '.join(parts['better'])) if parts['better'] else 'better on nothing'
    text += ('. **Worse** on ' + '; '.join(parts['worse']) if parts['worse']
             else '. Worse on nothing')
    if parts['same']:
        text += '. The same (within 1 %) on ' + '; '.join(parts['same'])
    effort = [f'rms force {_number("force_rms", scores["force_rms"])}'
              if math.isfinite(scores.get('force_rms', math.nan)) else '',
              f'{int(scores["saturated_steps"])} samples in saturation'
              if math.isfinite(scores.get('saturated_steps', math.nan)) else '']
    effort = [e for e in effort if e]
    return text + ('. Effort: ' + ', '.join(effort) if effort else '') + '.'


def verdict_section(doc: Document, runs: Sequence[RunRecord]):
    """Each controlled run against the passive run on the same road, then the ranking."""
    passive = next((run for run in runs if run.controller == 'passive'), None)
    if passive is None:
        doc.para('No passive run on this road: no verdict against passive.')
        return
    labels = run_labels(runs)
    doc.para("Verdicts over the scoring window (a change is the run's score over the "
             'passive one, minus 1: negative is better; within 1 % is "the same"):')
    doc.bullets(_sentence(label, run.scores, passive.scores, 'passive')
                for run, label in zip(runs, labels) if run is not passive)
    scores = {label: run.scores for run, label in zip(runs, labels)}
    order = ranking(scores)
    doc.table(['score', 'best', 'worst', 'order, best to worst'],
              [[VERDICT_LABELS[name], names[0], names[-1], ' < '.join(names)]
               for name, names in order.items()], 'llll')


def actuator_table(doc: Document, runs: Sequence[RunRecord]):
    """Tabulate the actuator's effort over the scoring window."""
    doc.para("Actuator effort over the scoring window (power `|F (x_c' - x_w')|`; energy "
             'its sum times the step; saturation: samples at the actuator limit):')
    doc.table(['controller'] + [f'{n} ({SCORES[n][0]})' for n in ACTUATOR_SCORES],
              [[label] + [_cell(run.scores, n) for n in ACTUATOR_SCORES]
               for run, label in zip(runs, run_labels(runs))])


FULL_RUN_SCORES = ('acc_rms', 'acc_max', 'acc_min', 'defl_max', 'fdyn_rms', 'fdyn_max',
                   'force_rms', 'energy', 'saturated_steps')


def full_run_table(doc: Document, runs: Sequence[RunRecord]):
    """Scores over the whole run, when the scoring window is shorter (ringing shows here)."""
    full = [run.meta.get('full_run_scores') for run in runs]
    if not runs or any(not f for f in full) or all(
            abs(run.window[1] - run.t[-1]) < 1e-6 and abs(run.window[0] - run.t[0]) < 1e-6
            for run in runs):
        return
    end = max(float(run.t[-1]) for run in runs)
    doc.para(f'Over the full run (0-{end:g} s), beside the scoring window '
             f'({runs[0].window[0]:g}-{runs[0].window[1]:g} s): what happens after the '
             'window counts here.')
    rows = []
    for run, label, scores in zip(runs, run_labels(runs), full):
        rows.append([label] + [_cell(scores, n) for n in FULL_RUN_SCORES])
    doc.table(['controller'] + [f'{n} ({SCORES[n][0]})' for n in FULL_RUN_SCORES], rows)


def _cell(scores: Mapping[str, float], name: str) -> str:
    x = scores.get(name)
    if x is None or not math.isfinite(float(x)):
        return 'n/a'
    if name == 'saturated_steps':
        return str(int(x))
    digits = {'m/s^2': 3, 'm': 5, 'N': 1, 'W': 1, 'J': 2}.get(SCORES[name][0], 4)
    return f'{float(x):.{digits}f}'


def validity_table(doc: Document, runs: Sequence[RunRecord]):
    """Where each run left the model's validity: lift-off, stop contacts, peak tire load."""
    flags = [run.meta.get('validity') for run in runs]
    if not runs or any(not f for f in flags):
        return
    doc.para("Model validity over the whole run (the paper's plant has a linear tire that "
             'can pull the wheel down and no bump stop, so these runs are valid only where '
             'the counts are zero): samples where the tire would be off the road '
             '(F_dyn at or beyond the static load), contacts with where a stop would be '
             '(travel beyond the limit), and the peak F_dyn over the static load.')
    doc.table(['controller', 'tire off the road (samples)', 'stop contacts',
               'peak F_dyn / F_static'],
              [[label, f"{f['airborne_samples']} of {f['samples']} "
                       f"({100 * f['airborne_samples'] / f['samples']:.1f} %)",
                str(f['stop_contacts']), f"{f['fdyn_peak_ratio']:.2f}"]
               for label, f in zip(run_labels(runs), flags)], 'lrrr')
