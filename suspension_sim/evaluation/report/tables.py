"""
The report's tables: scores, gains, constraints, the paper's numbers and its verdicts.

Each function appends its paragraphs and table to a :class:`~.markup.Document`; the runs
are those of one road (or of the mass study), in report order.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from suspension_sim.evaluation import paper
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.report.runs import (common_limit, controller_label,
                                                   CONTROLLER_ORDER, gains_of, mass_label, NOMINAL,
                                                   nominal_of, run_labels, with_nominal)
from suspension_sim.evaluation.scores import BASIC_SCORES, SCORES

#: Scores of the per-road tables, in order (the constraint checks have their own table).
TABLE_SCORES = BASIC_SCORES + ('acc_wk_rms',)

#: Decimal places per unit in the tables.
DECIMALS = {'m/s^2': 3, 'm': 5, 'N': 1}

#: The sources of :class:`RunRecord` that name a producer, not a bag.
PRODUCERS = ('simulate', 'graph')


def format_score(name: str, value: Any) -> str:
    """Format a score as the tables print it: decimals by its unit, checks as ok/VIOLATED."""
    if value is None:
        return 'n/a'
    if isinstance(value, (bool, np.bool_)):
        return 'ok' if value else 'VIOLATED'
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    value = float(value)
    if not math.isfinite(value):
        return 'n/a' if math.isnan(value) else str(value)
    unit = SCORES.get(name, ('-', ''))[0]
    if unit in DECIMALS:
        return f'{value:.{DECIMALS[unit]}f}'
    return f'{value:.4g}'


def format_with_unit(name: str, value: Any) -> str:
    """:func:`format_score` followed by the unit."""
    unit = SCORES.get(name, ('-', ''))[0]
    text = format_score(name, value)
    return text if unit == '-' or text == 'n/a' else f'{text} {unit}'


def format_percent(fraction: Any, sign: bool = True) -> str:
    """Return a fraction (0.123) as a percentage (+12.3 %); n/a when missing or not finite."""
    if fraction is None or not math.isfinite(float(fraction)):
        return 'n/a'
    return f'{100 * float(fraction):{"+" if sign else ""}.1f} %'


def meta_table(doc: Document, meta: Mapping[str, Any]):
    """``date``, ``machine``, ``command``, ``wall_time``, ``git_revision``, then the rest."""
    known = ('date', 'machine', 'command', 'wall_time', 'git_revision')
    keys = [k for k in known if k in meta] + [k for k in meta if k not in known]
    rows = []
    for key in keys:
        value = meta[key]
        if key == 'wall_time' and isinstance(value, (int, float)):
            value = f'{value:.1f} s'
        rows.append([key.replace('_', ' '), f'`{value}`' if key == 'command' else str(value)])
    doc.table(['', 'value'], rows, 'll')


def runs_table(doc: Document, runs: Sequence[RunRecord], base: Path | None = None):
    """Tabulate what each run was, its length and its bag (relative to ``base``)."""
    doc.table(['scenario', 'controller', 'mass', 'samples', 'duration (s)', 'bag'],
              [[run.scenario, controller_label(run.controller), mass_label(run),
                str(run.samples), f'{run.t[-1] - run.t[0]:.3f}' if run.samples else 'n/a',
                '-' if run.source in PRODUCERS else f'`{_relative(run.source, base)}`']
               for run in runs], 'lllrrl')


def _relative(path: str, base: Path | None) -> str:
    """Return ``path`` relative to ``base`` when it lies under it, else its last part."""
    if base is None:
        return path
    try:
        return Path(path).resolve().relative_to(Path(base).resolve()).as_posix()
    except ValueError:
        return Path(path).name


def legend_table(doc: Document):
    """Tabulate what every score means."""
    doc.para("Scores (`full_scores`, over each scenario's scoring window):")
    doc.table(['score', 'unit', 'meaning'],
              [[f'`{n}`', unit, text] for n, (unit, text) in SCORES.items()], 'lll')


def score_table(doc: Document, runs: Sequence[RunRecord]):
    """Return the objectives of each run, and any score outside SCORES the runs carry."""
    extras = []
    for run in runs:
        extras += [k for k in run.scores
                   if k not in SCORES and k not in extras and not isinstance(run.scores[k], str)]
    names = list(TABLE_SCORES) + extras
    headers = ['controller'] + [
        f'{n} ({SCORES[n][0]})' if n in SCORES else n for n in names]
    rows = [[label] + [format_score(n, run.scores.get(n)) for n in names]
            for run, label in zip(runs, run_labels(runs))]
    doc.table(headers, rows)


def gain_table(doc: Document, runs: Sequence[RunRecord]):
    """Eq. 11's gains against passive of the runs that have them."""
    with_gains = [(gains_of(run), label) for run, label in zip(runs, run_labels(runs))
                  if gains_of(run)]
    if not with_gains:
        doc.para('No performance gains (no controlled run beside a passive one).')
        return
    names = list(BASIC_SCORES) + [n for n in ('acc_wk_rms',)
                                  if any(n in gains for gains, _ in with_gains)]
    doc.para('Performance gains `P_g = 1 - |obj| / |obj_passive|` (eq. 11) against the passive '
             'run on the same road: positive is better than passive.')
    rows = [[label] + [format_percent(gains.get(n)) for n in names]
            for gains, label in with_gains]
    doc.table(['controller'] + names, rows)


def _check_cell(ok: Any, margin: Any, margin_name: str) -> str:
    """``ok`` or ``VIOLATED`` with the margin (limit - value) and its unit."""
    if ok is None:
        return 'n/a'
    verdict = 'ok' if ok else 'VIOLATED'
    return f'{verdict} (margin {format_with_unit(margin_name, margin)})'


def constraint_table(doc: Document, runs: Sequence[RunRecord]):
    """Travel and tire-load checks (eqs. 9-10) of each run, with their margins."""
    travel = common_limit(runs, 'travel_limit')
    doc.para('Constraints: travel `max |x_c - x_w| <= '
             + (format_with_unit('travel_limit', travel) if travel is not None else 'limit')
             + '` (eq. 10); tire load `rms F_dyn < (m_c + m_w) g` (eq. 9), with m_c the '
             'sprung mass the run carried (the lowest in the window for a varying mass), and '
             '`|F_dyn(t)| < (m_c(t) + m_w) g` at every sample (the tire never leaves the '
             'road). The bound column names the bound used. The margin is limit - value: '
             'negative when violated.')
    rows = []
    for run, label in zip(runs, run_labels(runs)):
        s = run.scores
        rows.append([label, bound_cell(s),
                     _check_cell(s.get('travel_ok'), s.get('travel_margin'), 'travel_margin'),
                     _check_cell(s.get('tire_load_ok'), s.get('tire_load_margin'),
                                 'tire_load_margin'),
                     _check_cell(s.get('tire_load_peak_ok'), s.get('tire_load_peak_margin'),
                                 'tire_load_peak_margin')])
    doc.table(['controller', 'tire-load bound', 'travel (eq. 10)', 'tire load, rms (eq. 9)',
               'tire load, peak'], rows, 'lrrrr')


def bound_cell(scores: Mapping[str, Any]) -> str:
    """Return the tire-load bound a run was judged against, with the sprung mass it stands for."""
    static, mass = scores.get('static_wheel_load'), scores.get('bound_mass')
    if static is None:
        return 'n/a'
    text = format_with_unit('static_wheel_load', static)
    return text if mass is None else f'{text} (m_c {float(mass):.2f} kg)'


def _difference(measured: Any, published: float, name: str) -> str:
    if measured is None or not math.isfinite(float(measured)):
        return 'n/a'
    delta = float(measured) - published
    text = format_score(name, delta)
    text = text if text.startswith('-') else '+' + text
    return f'{text} ({format_percent(delta / published) if published else "n/a"})'


def paper_bump_table(doc: Document, runs: Sequence[RunRecord]):
    """Return the bump scores beside the paper's Table, and the paper's rows that were not run."""
    columns = list(paper.BUMP_COLUMNS)
    doc.para(f"Beside the paper's numbers ({paper.SOURCE}). Difference = measured - paper "
             "(in % of the paper). The paper's peak is read as `acc_max`, its largest "
             'positive value (the largest magnitude is in the `acc_min` column above).')
    headers = ['controller']
    for name in columns:
        unit = SCORES[name][0]
        headers += [f'{name} ({unit})', 'paper', 'difference']
    rows = []
    for run, label in zip(runs, run_labels(runs)):
        published = paper.BUMP.get(run.controller)
        row = [label]
        for name in columns:
            measured = run.scores.get(name)
            if published is None:
                row += [format_score(name, measured), 'not in the paper', '']
            else:
                # The paper's values as printed, so they can be found in the report.
                row += [format_score(name, measured), str(published[name]),
                        _difference(measured, published[name], name)]
        rows.append(row)
    ran = {run.controller for run in runs}
    for controller in paper.PAPER_CONTROLLERS:
        if controller not in ran:
            rows.append([controller_label(controller)]
                        + [cell for name in columns
                           for cell in ('not run', str(paper.BUMP[controller][name]), '')])
    doc.table(headers, rows)


def _reduction(runs: Sequence[RunRecord], against: str) -> float | None:
    """Measured ``1 - rms_tdannc / rms_against`` of body acceleration, None if a run is absent."""
    by = {run.controller: run for run in runs}
    if 'tdannc' not in by or against not in by:
        return None
    mine, other = by['tdannc'].scores.get('acc_rms'), by[against].scores.get('acc_rms')
    if mine is None or other is None or not float(other):
        return None
    return 1.0 - float(mine) / float(other)


def reduction_table(doc: Document, scenario: str, runs: Sequence[RunRecord]):
    """Return the rms reduction by TDANNC against each run the paper compares it with here."""
    published = paper.tdannc_reduction(scenario)
    if published is None:
        return
    doc.para('Reduction of the rms body acceleration by TDANNC, `1 - rms_TDANNC / rms_other`, '
             'as the paper states it:')
    rows = [[controller_label(other), format_percent(_reduction(runs, other), sign=False),
             f'{value:.2f} %'] for other, value in published.items()]
    doc.table(['against', 'measured', 'paper'], rows)


def _limits_verdict(run: RunRecord) -> tuple[str, str, str]:
    """Measured and claimed 'keeps the limits' of one +25 % run, and whether they agree."""
    s = run.scores
    keeps = (None if 'travel_ok' not in s or 'tire_load_ok' not in s
             else bool(s['travel_ok']) and bool(s['tire_load_ok']))
    claim = paper.PLUS25_KEEPS_LIMITS.get(run.controller)
    measured = ('n/a' if keeps is None
                else 'keeps the limits' if keeps else 'breaks a limit')
    said = ('not stated' if claim is None
            else 'keeps the limits' if claim else 'breaks a limit')
    agree = ('' if claim is None or keeps is None
             else 'agrees' if claim == keeps else 'differs')
    return measured, said, agree


def plus25_verdict(doc: Document, runs: Sequence[RunRecord]):
    """Return the +25 % bump runs against the paper's section 4.4: limits, then comfort."""
    doc.para(f'Paper (section 4.4): "{paper.PLUS25_CLAIM}"')
    rows = []
    for run, label in zip(runs, run_labels(runs)):
        s = run.scores
        rows.append([label,
                     _check_cell(s.get('travel_ok'), s.get('travel_margin'), 'travel_margin'),
                     _check_cell(s.get('tire_load_ok'), s.get('tire_load_margin'),
                                 'tire_load_margin'),
                     *_limits_verdict(run)])
    doc.table(['controller', 'travel', 'tire load, rms', 'measured', 'paper', 'verdict'],
              rows, 'lrrlll')
    versus = {c: _reduction(runs, c) for c in CONTROLLER_ORDER if c != 'tdannc'}
    versus = {c: v for c, v in versus.items() if v is not None}
    if not versus:
        doc.para('No TDANNC run beside another on this road: the comfort claim is not checked.')
        return
    text = (f'Comfort: the paper gives {paper.PLUS25_COMFORT_GAIN:.2f} % without saying '
            'against which run. Measured reduction of the rms body acceleration by TDANNC: '
            + '; '.join(f'{format_percent(v, sign=False)} against {controller_label(c)}'
                        for c, v in versus.items()) + '.')
    doc.para(text)


def _ratio(run: RunRecord, base: RunRecord, name: str) -> float:
    """``run / base`` of a score, NaN when either is missing or the base is zero."""
    a, b = run.scores.get(name), base.scores.get(name)
    if a is None or b is None or not float(b):
        return math.nan
    return float(a) / float(b)


def mass_table(doc: Document, study: Sequence[RunRecord], nominal: Sequence[RunRecord]):
    """Return the study's runs beside their nominal runs: mass range, scores, change, checks."""
    names = ('acc_max', 'acc_min', 'acc_rms', 'defl_max', 'fdyn_max')
    headers = (['scenario', 'controller', 'mass', 'm_c (kg)']
               + [f'{n} ({SCORES[n][0]})' for n in names]
               + ['acc_rms vs nominal', 'tire-load bound', 'travel', 'tire load, rms',
                  'tire load, peak'])
    rows = []
    for run in with_nominal(study, nominal):
        m = run['sprung_mass']
        span = (f'{m.min():.2f}' if np.ptp(m) < 1e-9 else f'{m.min():.2f}-{m.max():.2f}')
        change = ''
        if mass_label(run) != NOMINAL:
            base = nominal_of(run, nominal)
            change = ('no nominal run' if base is None
                      else format_percent(_ratio(run, base, 'acc_rms') - 1.0))
        s = run.scores
        rows.append([run.scenario, controller_label(run.controller), mass_label(run), span]
                    + [format_score(n, s.get(n)) for n in names]
                    + [change, bound_cell(s), format_score('travel_ok', s.get('travel_ok')),
                       format_score('tire_load_ok', s.get('tire_load_ok')),
                       format_score('tire_load_peak_ok', s.get('tire_load_peak_ok'))])
    doc.table(headers, rows, 'lllr' + 'r' * len(names) + 'rrrrr')
