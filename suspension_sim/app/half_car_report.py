"""
The half car's report section: tables, verdicts and figures of :mod:`.half_car_stage`.

Each function takes the stage's :class:`~.half_car_stage.HalfCarStage` (``stage``).

Every number is written from the stage's scores (:func:`cell`, :func:`mean_cell`); every
verdict from those numbers: on the random roads by the paired difference from passive over
the road seeds (95 % CI, Holm-corrected), on the bump from its one deterministic run per
law, which has no interval and says so.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from suspension_sim.evaluation.paired_statistics import ALPHA, Estimate, mean_ci
from suspension_sim.evaluation.report.markup import Document

BUMP = 'bump'
RANDOM = 'random_d'
#: The laws the issue names: passive, skyhook, TDC and TDANNC, each per corner. The full
#: stage runs every registered law (each runs per corner, tests/test_half_car_runs.py).
NAMED_LAWS = ('passive', 'skyhook', 'tdc', 'tdannc')
#: Scores compared with passive seed by seed on the random roads: comfort, then tire load.
VERDICT_SCORES = ('heave_acceleration_wk_rms', 'pitch_acceleration_wk_rms',
                  'front_fdyn_rms', 'rear_fdyn_rms')

#: Comfort columns: score -> header. The pitch's Wk is a comparison on one weighting (ISO
#: 2631-1 weights a rotation with We), not the standard's comfort figure.
COMFORT_COLUMNS = {
    'heave_acceleration_rms': 'heave acc. rms (m/s^2)',
    'heave_acceleration_wk_rms': 'heave acc. Wk rms (m/s^2)',
    'pitch_acceleration_rms': 'pitch acc. rms (rad/s^2)',
    'pitch_acceleration_wk_rms': 'pitch acc. Wk rms (rad/s^2)',
}
#: Per-corner columns: score -> (header, scale to the header's unit).
CORNER_COLUMNS = {
    'front_travel_max': ('front travel max (mm)', 1e3),
    'rear_travel_max': ('rear travel max (mm)', 1e3),
    'front_travel_rms': ('front travel rms (mm)', 1e3),
    'rear_travel_rms': ('rear travel rms (mm)', 1e3),
    'front_fdyn_rms_ratio': ('front F_dyn rms / static', 1.0),
    'rear_fdyn_rms_ratio': ('rear F_dyn rms / static', 1.0),
    'front_fdyn_max_ratio': ('front F_dyn max / static', 1.0),
    'rear_fdyn_max_ratio': ('rear F_dyn max / static', 1.0),
    'front_force_rms': ('front force rms (N)', 1.0),
    'rear_force_rms': ('rear force rms (N)', 1.0),
    'front_energy': ('front energy (J)', 1.0),
    'rear_energy': ('rear energy (J)', 1.0),
}
LABELS = {'heave_acceleration_wk_rms': 'heave Wk', 'pitch_acceleration_wk_rms': 'pitch Wk',
          'front_fdyn_rms': 'front F_dyn rms', 'rear_fdyn_rms': 'rear F_dyn rms'}
COMFORT_VERDICT = VERDICT_SCORES[:2]
#: The smallest change from passive (%) a verdict counts: the +0.1 % the table prints.
SMALLEST = 0.05
ACCELERATION_FIGURE = 'bump_acceleration.png'
TRAVEL_FIGURE = 'bump_travel.png'


def scale(name: str) -> float:
    """Return the factor from a score's SI value to its table's unit."""
    return CORNER_COLUMNS[name][1] if name in CORNER_COLUMNS else 1.0


def cell(name: str, value: float) -> str:
    """Format one run's score as its table prints it (4 significant digits)."""
    return '-' if not math.isfinite(value) else f'{value * scale(name):.4g}'


def mean_cell(name: str, values: Sequence[float]) -> str:
    """Format the mean over seeds with its 95 % CI half-width (Student t)."""
    estimate = mean_ci([v * scale(name) for v in values])
    if not math.isfinite(estimate.mean):
        return '-'
    if not math.isfinite(estimate.half):
        return f'{estimate.mean:.4g}'
    return f'{estimate.mean:.4g} ± {estimate.half:.2g}'


def _rows(stage: Any, road: str, columns: Sequence[str]) -> list[list[str]]:
    rows = []
    for law in stage.plan.laws:
        if road == BUMP:
            scores = stage.bump.get(law)
            row = [cell(n, scores[n]) for n in columns] if scores else None
        else:
            seeds = stage.random.get(law, {})
            row = ([mean_cell(n, [s[n] for s in seeds.values()]) for n in columns]
                   if seeds else None)
        rows.append([law] + (row or ['not scored'] * len(columns)))
    return rows


def score_tables(doc: Document, stage: Any, road: str) -> None:
    """Write the comfort table and the per-corner table of ``road``."""
    doc.table(['law per corner', *COMFORT_COLUMNS.values()],
              _rows(stage, road, list(COMFORT_COLUMNS)))
    doc.table(['law per corner', *(h for h, _ in CORNER_COLUMNS.values())],
              _rows(stage, road, list(CORNER_COLUMNS)))


def _change(stage: Any, law: str, name: str) -> tuple[float, float, bool | None]:
    """
    Return ``(change %, CI half %, sure)`` of a law's score against passive's.

    On the bump one run each: no interval (NaN) and ``sure`` None. On the random roads the
    paired difference over seeds over passive's mean; ``sure``: its CI excludes 0 and its
    Holm-adjusted p is below :data:`ALPHA`.
    """
    if law not in stage.verdicts:
        return math.nan, math.nan, False
    estimate: Estimate = stage.verdicts[law][name]
    base = float(np.mean([s[name] for s in stage.random['passive'].values()]))
    sure = estimate.excludes_zero() and estimate.p_holm < ALPHA
    return 100.0 * estimate.mean / base, 100.0 * estimate.half / base, sure


def _bump_change(stage: Any, law: str, name: str) -> tuple[float, float, None]:
    if law not in stage.bump or 'passive' not in stage.bump:
        return math.nan, math.nan, None
    base = stage.bump['passive'][name]
    return 100.0 * (stage.bump[law][name] - base) / base, math.nan, None


def verdict(changes: dict[str, tuple[float, float, bool | None]]) -> str:
    """
    Say in words what the comfort changes show: better, WORSE, mixed or not shown.

    ``changes``: score -> ``(change %, CI half %, sure)``, ``sure`` None for one
    deterministic run (its difference is exact, not a sample).
    """
    comfort = [changes[name] for name in COMFORT_VERDICT]
    if any(math.isnan(c[0]) for c in comfort):
        return 'not scored'
    # A deterministic change below what the table prints (0.1 %) is no change.
    shown = [c for c in comfort if c[2] is True or (c[2] is None and abs(c[0]) >= SMALLEST)]
    lower = [c for c in shown if c[0] < 0.0]
    higher = [c for c in shown if c[0] > 0.0]
    if higher and not lower:
        return 'WORSE than passive in comfort'
    if higher:
        return 'mixed: one of heave and pitch better than passive, the other WORSE'
    if len(lower) == len(comfort):
        return 'better than passive in heave and pitch comfort'
    if lower:
        return 'better than passive in one of heave and pitch, no difference shown in the other'
    return 'no difference from passive shown'


def costs(stage: Any, law: str, road: str,
          changes: dict[str, tuple[float, float, bool | None]]) -> list[str]:
    """
    Name what a law costs against passive: more tire load, travel or load past the limits.

    A tire-load change counts as it does in :func:`verdict`; travel past a corner's limit
    and a dynamic tire load above the static one (the tire would lift off: the half car has
    no lift-off) count where the law has more such runs than passive (one run on the bump,
    one per seed).
    """
    found = []
    for corner in ('front', 'rear'):
        value, _, sure = changes[f'{corner}_fdyn_rms']
        if value >= SMALLEST and sure is not False:
            found.append(f'{corner} tire load {value:+.1f} %')

    def runs(name):
        if road == BUMP:
            return [stage.bump[name]] if name in stage.bump else []
        return list(stage.random.get(name, {}).values())

    for corner in ('front', 'rear'):
        for score, what in ((f'{corner}_travel_margin', 'travel past its limit'),
                            (f'{corner}_fdyn_max_ratio', 'tire load above static (lift-off)')):
            past = [sum(1 for s in runs(name) if (s[score] < 0.0 if 'margin' in score
                                                  else s[score] > 1.0))
                    for name in (law, 'passive')]
            if past[0] > past[1]:
                found.append(f'{corner} {what}' + ('' if road == BUMP else
                                                   f' on {past[0]} of {len(runs(law))} seeds '
                                                   f'(passive {past[1]})'))
    return found


def _percent(change: tuple[float, float, bool | None]) -> str:
    value, half, sure = change
    if math.isnan(value):
        return '-'
    text = f'{value:+.1f} %' if math.isnan(half) else f'{value:+.1f} ± {half:.1f} %'
    return text + (' *' if sure else '')


def verdict_table(doc: Document, stage: Any, road: str) -> None:
    """Write each law's change from passive, its verdict and its cost (force per corner)."""
    rows = []
    bump = road == BUMP
    for law in stage.plan.laws[1:]:
        changes = {name: (_bump_change if bump else _change)(stage, law, name)
                   for name in VERDICT_SCORES}
        source = stage.bump.get(law) if bump else None
        if not bump and stage.random.get(law):
            source = {n: float(np.mean([s[n] for s in stage.random[law].values()]))
                      for n in ('front_force_rms', 'rear_force_rms')}
        cost = (f'{source["front_force_rms"]:.0f} / {source["rear_force_rms"]:.0f}'
                if source else '-')
        found = costs(stage, law, road, changes)
        rows.append([law, *(_percent(changes[n]) for n in VERDICT_SCORES), cost,
                     verdict(changes) + (f'; at a cost: {", ".join(found)}' if found else '')])
    doc.table(['law per corner', *(f'{LABELS[n]} vs passive' for n in VERDICT_SCORES),
               'force rms front / rear (N)', 'verdict'], rows, align='l' + 'r' * 5 + 'l')


def _crest(record, track: str) -> float:
    """Return the time (s) of the road's crest under a track's wheel."""
    return float(record.t[int(np.argmax(record[f'{track}_road_height']))])


def figure_data(stage: Any) -> dict:
    """
    Return what the bump figures draw: time, the crest under each wheel, and per law.

    ``series``: law -> channel -> values over the score window (``heave_acceleration``,
    ``pitch_acceleration``, ``front_deflection``, ``rear_deflection``); the named laws only.
    """
    records = {law: r for law, r in stage.bump_records.items()
               if law in NAMED_LAWS and law in stage.bump}
    first = next(iter(records.values()))
    mask = first.window_mask()
    channels = ('heave_acceleration', 'pitch_acceleration', 'front_deflection',
                'rear_deflection')
    return {'t': first.t[mask], 'front_crest': _crest(first, 'front'),
            'rear_crest': _crest(first, 'rear'),
            'series': {law: {c: r[c][mask] for c in channels} for law, r in records.items()}}


def draw_figures(stage: Any) -> dict:
    """Draw the bump's acceleration and travel figures into the stage's folder."""
    from matplotlib.figure import Figure

    data = figure_data(stage)
    panels = {ACCELERATION_FIGURE: (('heave_acceleration', 'heave acceleration (m/s^2)', 1.0),
                                    ('pitch_acceleration', 'pitch acceleration (rad/s^2)',
                                     1.0)),
              TRAVEL_FIGURE: (('front_deflection', 'front travel (mm)', 1e3),
                              ('rear_deflection', 'rear travel (mm)', 1e3))}
    for filename, rows in panels.items():
        fig = Figure(figsize=(8.0, 5.5))
        axes = fig.subplots(len(rows), 1, sharex=True)
        for ax, (channel, label, factor) in zip(axes, rows):
            for law, series in data['series'].items():
                ax.plot(data['t'], series[channel] * factor, label=law, linewidth=1.0)
            for name, style in (('front', '--'), ('rear', ':')):
                ax.axvline(data[f'{name}_crest'], color='k', linestyle=style, linewidth=0.8,
                           label=f'bump crest under the {name} wheel')
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=7, ncol=3)
        axes[-1].set_xlabel('time (s)')
        fig.tight_layout()
        fig.savefig(stage.folder / filename, dpi=100)
        stage.figures[filename] = data
    return data


def passive_limits(stage: Any) -> str:
    """Say how often passive itself passes the travel limit and the static tire load."""
    runs = list(stage.random.get('passive', {}).values())
    parts = []
    for corner in ('front', 'rear'):
        travel = sum(1 for s in runs if s[f'{corner}_travel_margin'] < 0.0)
        load = sum(1 for s in runs if s[f'{corner}_fdyn_max_ratio'] > 1.0)
        parts.append(f'{corner}: travel past its limit on {travel}, a dynamic tire load above '
                     f'the static one on {load}')
    return (f'Passive on this road, of {len(runs)} seeds: ' + '; '.join(parts) + ' (the tire '
            'would lift off; the half car does not model lift-off, so its tire loads past '
            "the static one are a linear model's, not a car's). A cost below counts where a "
            'law passes a limit on more seeds than passive.')


def draw_section(doc: Document, stage: Any, prefix: str, heading: int = 2) -> None:
    """Draw the half car's section: what ran, the tables, the verdicts and the figures."""
    plan, sub = stage.plan, heading + 1
    seeds = len(plan.seeds)
    doc.heading(heading, 'The half car: heave and pitch, the front wheel then the rear')
    doc.para('The half car (docs/half-car.md: heave, pitch and both wheel hops, the Du & '
             'Zhang values) run in-process by `run_model`, ideal sensors, each corner its own '
             'instance of the law on its share of the body by the lever rule (decentralised '
             "control); the rear wheel runs on the front wheel's road the wheelbase over "
             'the speed later. Laws: ' + ', '.join(f'`{law}`' for law in plan.laws)
             + ". The quarter-car laws run per corner with the quarter car's gains "
             "(`controllers.yaml`, the mass estimate set to the corner's share), not tuned "
             'for the half car; the `vehicle_` laws are one law over both actuators '
             '(multi-input LQR and MPC on the linear half car, the preview one also given '
             "the rear wheel's road from the front's: `vehicle_controllers.yaml`). In the "
             'tables, "law per corner" names either.')
    crests = figure_data(stage)
    doc.heading(sub, f'Bump: the front wheel first, the rear {stage.delays[BUMP]:.2f} s later')
    doc.para(f'`{BUMP}` at {stage.speeds[BUMP]:g} m/s, its crest under the front wheel at '
             f'{crests["front_crest"]:.3f} s and under the rear at {crests["rear_crest"]:.3f} '
             "s, scored over the scenario's window; "
             'one deterministic run per law (n = 1): a difference is exact for this bump, '
             'with no interval, and says nothing of other bumps.')
    score_tables(doc, stage, BUMP)
    verdict_table(doc, stage, BUMP)
    doc.image(f'{prefix}{ACCELERATION_FIGURE}', 'Bump: heave and pitch acceleration, the '
              'crest under the front wheel (dashed) then the rear (dotted)')
    doc.image(f'{prefix}{TRAVEL_FIGURE}', 'Bump: front and rear suspension travel')
    doc.heading(sub, f'Random road (ISO 8608 class D) under both tracks, {seeds} road seeds')
    doc.para(f'`{RANDOM}` at {stage.speeds[RANDOM]:g} m/s, seeds '
             f'{", ".join(str(s) for s in plan.seeds)}; the rear track is the front one '
             f'{stage.delays[RANDOM]:.2f} s later. Each cell is the mean over the seeds ± '
             'the 95 % CI half-width (Student t).')
    score_tables(doc, stage, RANDOM)
    doc.para(passive_limits(stage))
    doc.para('Change from passive, paired seed by seed (the same road for both): the mean '
             "difference over passive's mean ± its 95 % CI half-width; `*`: the CI excludes "
             '0 and the Holm-adjusted p (over every law and these four scores) is below '
             f'{ALPHA:.2f}. A verdict counts only the starred changes.'
             + ('' if seeds > 1 else ' With one seed there is no interval: no verdict.'))
    verdict_table(doc, stage, RANDOM)
    if stage.failed:
        doc.para('Not scored (left out of the tables): ' + '; '.join(
            f'{law} on {road} ({why})' for law, road, why in stage.failed))
    doc.para(f'{len(plan.laws) * (1 + seeds)} runs in {stage.seconds:.0f} s. Files under '
             f'`{prefix or "./"}`: `half_car.md`, `scores.json` (the scores of every run, the '
             'paired differences). Regenerate alone: `suspension half-car --out DIR`.')
