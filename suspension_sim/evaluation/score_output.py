"""The output of ``suspension score``: text tables, the JSON document, ``scores.csv``."""

from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np
from suspension_sim.evaluation.analysis import AnalysisError
from suspension_sim.evaluation.bag_scores import RunScore
from suspension_sim.evaluation.coverage import Coverage
from suspension_sim.evaluation.scores import BASIC_SCORES, EXTRA_OBJECTIVES, SCORES


def _plain(value):
    """Return a JSON-ready copy: arrays to lists, non-finite floats to None, paths to text."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def run_document(run: RunScore) -> dict:
    """One run as a JSON-ready dict (spectrum arrays as lists; NaN as null)."""
    frequency, magnitude = run.spectrum
    return _plain({
        'path': run.path, 'scenario': run.scenario, 'controller': run.controller,
        'controller_run': run.controller_text, 'controller_gains': run.controller_gains,
        'mass': run.mass, 'score_window': list(run.window), 'sampling_rate': run.sampling_rate,
        'samples': run.samples, 'states': run.states, 'scores': run.scores,
        'gains': run.gains, 'gains_against': run.reference,
        'units': {name: SCORES[name][0] for name in run.scores if name in SCORES},
        'spectrum': {'frequency': frequency, 'magnitude': magnitude,
                     'units': ['Hz', 'm/s^2']},
        'counts': run.counts, 'finished': run.finished, 'scored_span': list(run.scored_span),
        'coverage': coverage_document(run.coverage), 'partial': run.partial})


def coverage_document(covered: Coverage | None) -> dict | None:
    """Return a run's samples expected, present and missing as JSON (None: not known)."""
    return None if covered is None else _plain({
        'expected_samples': covered.expected, 'present_samples': covered.present,
        'missing_samples': covered.missing, 'gaps': covered.gaps,
        'covered': list(covered.covered), 'complete': covered.complete,
        'missing_ranges': [list(r) for r in covered.missing_ranges]})


def scores_document(runs: Sequence[RunScore]) -> list[dict]:
    """Return the JSON document of ``suspension score --json``: one dict per run."""
    return [run_document(run) for run in runs]


def _format_value(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return 'yes' if value else 'NO'
    return f'{value:.5g}'


def format_run(run: RunScore) -> str:
    """Return the text table of one run: scores with units, constraint verdicts, gains."""
    lo, hi = run.window
    first, last = run.scored_span
    title = (f'{run.path}: {run.scenario} / {run.controller_text} (mass {run.mass}, scored '
             f'over {lo:g}..{hi:g} s, samples at {first:g}..{last:g} s, {run.samples} of '
             f'{run.states} states at {run.sampling_rate:.6g} Hz)')
    lines = [title, '-' * len(title)]
    if run.coverage is not None:
        lines.append(f'recording: {run.coverage.describe()}')
    if run.partial is not None:
        lines.append(run.partial['text'])
        lines.extend(f'damaged: {line}' for line in run.partial['damage'])
    gains = run.gains or {}
    lines.append(f'{"score":<22} {"value":>12} {"unit":<6} {"gain":>8}  description')
    for name, value in run.scores.items():
        unit, description = SCORES.get(name, ('', ''))
        gain = gains.get(name)
        gain_text = '' if gain is None else (
            'n/a' if not math.isfinite(gain) else f'{100 * gain:+.1f}%')
        lines.append(f'{name:<22} {_format_value(value):>12} {unit:<6} {gain_text:>8}  '
                     f'{description}')
    if run.reference is not None:
        lines.append(f'gain: eq. 11, 1 - |score| / |passive score|, against {run.reference}')
    elif run.controller == 'passive' and run.controller_text == 'passive':
        lines.append('gain: none (this is a passive run)')
    else:
        lines.append('gain: none (no passive run of the same scenario, road and mass '
                     'among the bags)')
    frequency, magnitude = run.spectrum
    if magnitude.size > 1:
        peak = int(np.argmax(magnitude[1:])) + 1
        lines.append(f'spectrum: {magnitude.size} bins over 0-{frequency[-1]:g} Hz '
                     f'(resolution {frequency[1]:.3g} Hz), largest {magnitude[peak]:.4g} '
                     f'm/s^2 at {frequency[peak]:.3g} Hz')
    done = run.finished
    if done is not None:
        shown = ', '.join(f'{k} {v}' for k, v in done.items() if k != 'loop_seconds')
        lines.append(f'plant: {shown}')
    else:
        lines.append('plant: no finished event (the run did not end normally)')
    return '\n'.join(lines)


def format_scores(runs: Sequence[RunScore]) -> str:
    """Return the text report of ``suspension score``: one table per run."""
    return '\n\n'.join(format_run(run) for run in runs)


#: Objectives with a gain column in ``scores.csv``.
GAIN_NAMES = BASIC_SCORES + EXTRA_OBJECTIVES


def scores_csv(runs: Sequence[RunScore]) -> str:
    """``scores.csv``: one row per run (scores, then ``gain_<score>``; empty without)."""
    names = list(SCORES)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator='\n')
    writer.writerow(['path', 'scenario', 'controller', 'mass', 'window_start', 'window_end',
                     'samples', 'expected_samples', 'missing_samples', *names, 'gains_against',
                     *(f'gain_{n}' for n in GAIN_NAMES)])
    for run in runs:
        values = []
        for name in names:
            value = run.scores.get(name, '')
            values.append(str(bool(value)).lower() if isinstance(value, (bool, np.bool_))
                          else repr(float(value)) if value != '' else '')
        gains = run.gains or {}
        gain_values = ['' if gains.get(n) is None or not math.isfinite(gains[n])
                       else repr(float(gains[n])) for n in GAIN_NAMES]
        writer.writerow([str(run.path), run.scenario, run.controller_text, run.mass,
                         repr(run.window[0]), repr(run.window[1]), run.samples,
                         '' if run.coverage is None else run.coverage.expected,
                         '' if run.coverage is None else run.coverage.missing, *values,
                         '' if run.reference is None else str(run.reference), *gain_values])
    return buffer.getvalue()


def write_scores(runs: Sequence[RunScore], directory: str | os.PathLike) -> list[Path]:
    """
    Write ``scores.json`` (as ``--json`` prints) and ``scores.csv`` into ``directory``.

    Returns the two paths. Raises :class:`AnalysisError` when they cannot be written.
    """
    directory = Path(directory)
    targets = [directory / 'scores.json', directory / 'scores.csv']
    try:
        directory.mkdir(parents=True, exist_ok=True)
        targets[0].write_text(json.dumps(scores_document(runs), indent=2) + '\n',
                              encoding='utf-8')
        targets[1].write_text(scores_csv(runs), encoding='utf-8')
    except OSError as exc:
        raise AnalysisError(f'{directory}: cannot write the scores ({exc.strerror or exc})') \
            from None
    return targets
