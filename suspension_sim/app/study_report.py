"""
The atlas of a study: statistics, degradation curves, the win map and ``study.md``.

Comfort is the rms body acceleration over the passive suspension's in the same condition
and replicate (same road, same plant: a paired ratio, 1 = passive). Every mean is given
with its 95 % confidence interval, Student's t on the replicates. The paper's claim that
the NN compensator handles uncertainty is tested as the paired difference TDANNC - TDC
(the same law without and with the compensator) along the uncertainty axes.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from suspension_sim.app.study_config import AXES, StudyConfig
from suspension_sim.evaluation.report.markup import Document

#: Two-sided 95 % Student t quantiles for 1..30 degrees of freedom (then the normal 1.96).
T95 = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
       2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
       2.060, 2.056, 2.052, 2.048, 2.045, 2.042)


#: The axes along which the paired TDANNC - TDC difference is tested: the model's
#: uncertainty (mass estimate, sprung mass, plant parameters) and the real sensors and
#: actuator the compensator would also have to absorb.
UNCERTAINTY_AXES = ('mass_estimate_ratio', 'sprung_mass', 'parameter_spread', 'sensor_noise',
                    'actuator_bandwidth', 'actuator_delay')


def mean_ci(values: Sequence[float]) -> tuple[float, float, float, int]:
    """``(mean, standard deviation, 95 % CI half-width, n)``; NaN spread for n < 2."""
    x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    n = x.size
    if n == 0:
        return math.nan, math.nan, math.nan, 0
    if n == 1:
        return float(x[0]), math.nan, math.nan, 1
    std = float(np.std(x, ddof=1))
    t = T95[n - 2] if n - 1 <= len(T95) else 1.96
    return float(np.mean(x)), std, t * std / math.sqrt(n), n


def with_comfort(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows with ``comfort``: acc_rms over the passive run of the same condition/replicate."""
    passive = {(r['condition'], r['replicate']): r['acc_rms'] for r in rows
               if r['controller'] == 'passive'}
    out = []
    for r in rows:
        reference = passive.get((r['condition'], r['replicate']))
        out.append(dict(r, comfort=r['acc_rms'] / reference if reference else math.nan))
    return out


def _on_axis(rows, config: StudyConfig, axis: str, value: Any) -> list[dict[str, Any]]:
    """Return the rows of the condition that is the nominal point with ``axis`` at ``value``."""
    target = dict(config.nominal, **{axis: value})
    return [r for r in rows if all(r[a] == target[a] for a in AXES)]


def curves(rows, config: StudyConfig, score: str) -> dict[str, dict[str, list]]:
    """Per axis and controller: ``(value, mean, ci)`` of ``score`` along the axis."""
    out: dict[str, dict[str, list]] = {}
    for axis, values in config.axes.items():
        out[axis] = {}
        for name in config.controllers:
            points = []
            for value in values:
                chosen = [r[score] for r in _on_axis(rows, config, axis, value)
                          if r['controller'] == name]
                mean, _, ci, _ = mean_ci(chosen)
                points.append((value, mean, ci))
            out[axis][name] = points
    return out


def win_map(rows, config: StudyConfig) -> list[list[str]]:
    """
    Return the winner of every map cell, rows along the map's y axis.

    The winner has the lowest mean comfort among the controllers that kept the travel
    (eq. 10) and tire-load (eq. 9) limits in every run of the cell; ``*`` marks a cell
    where none did (the lowest comfort is given).
    """
    (x, y), (xs, ys) = config.map_axes, config.map_values
    grid = []
    for vy in ys:
        line = []
        for vx in xs:
            target = dict(config.nominal, **{x: vx, y: vy})
            cell = [r for r in rows if all(r[a] == target[a] for a in AXES)]
            stats = {}
            for name in config.controllers:
                mine = [r for r in cell if r['controller'] == name]
                feasible = all(r['travel_ratio'] <= 1.0 and r['tire_ratio'] < 1.0
                               for r in mine)
                stats[name] = (not feasible, mean_ci([r['comfort'] for r in mine])[0])
            best = min(stats, key=lambda n: (stats[n][0], stats[n][1]))
            line.append(best + ('*' if stats[best][0] else ''))
        grid.append(line)
    return grid


def nn_claim(rows, config: StudyConfig) -> list[tuple[str, Any, float, float, str]]:
    """Paired TDANNC - TDC comfort along the uncertainty axes: (axis, value, mean, ci, verdict)."""
    if not {'tdc', 'tdannc'} <= set(config.controllers):
        return []
    out = []
    for axis in UNCERTAINTY_AXES:
        for value in config.axes.get(axis, ()):
            chosen = _on_axis(rows, config, axis, value)
            by = {(r['replicate'], r['controller']): r['comfort'] for r in chosen}
            diffs = [by[(k, 'tdannc')] - by[(k, 'tdc')] for k in range(config.replicates)
                     if (k, 'tdannc') in by and (k, 'tdc') in by]
            mean, _, ci, n = mean_ci(diffs)
            if n < 2 or not math.isfinite(ci):
                verdict = 'too few runs'
            elif mean + ci < 0.0:
                verdict = 'TDANNC better'
            elif mean - ci > 0.0:
                verdict = 'TDANNC worse'
            else:
                verdict = 'no significant difference'
            out.append((axis, value, mean, ci, verdict))
    return out


def _figures(rows, config: StudyConfig, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    axes = list(config.axes)
    fig, grid = plt.subplots(2, len(axes), figsize=(3.2 * len(axes), 6.0), squeeze=False)
    for row, score, label in ((0, 'comfort', 'rms acc / passive'),
                              (1, 'travel_ratio', 'max travel / limit')):
        data = curves(rows, config, score)
        for col, axis in enumerate(axes):
            ax = grid[row][col]
            for name, points in data[axis].items():
                xs = [str(p[0]) if axis == 'road_class' else p[0] for p in points]
                ax.errorbar(xs, [p[1] for p in points], yerr=[p[2] for p in points],
                            marker='o', markersize=3, capsize=2, label=name)
            ax.set_xlabel(f'{axis} ({AXES[axis]})')
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
    grid[0][0].legend(fontsize=7)
    fig.suptitle('Degradation along each axis (mean, 95 % CI)', fontsize=10)
    fig.tight_layout()
    degradation = out / 'study_degradation.png'
    fig.savefig(degradation, dpi=110)
    plt.close(fig)

    winners = win_map(rows, config)
    names = list(config.controllers)
    codes = np.array([[names.index(w.rstrip('*')) for w in line] for line in winners])
    (x, y), (xs, ys) = config.map_axes, config.map_values
    fig, ax = plt.subplots(figsize=(1.3 * len(xs) + 2.5, 0.8 * len(ys) + 1.8))
    ax.imshow(codes, cmap='tab10', vmin=0, vmax=9, aspect='auto', origin='lower')
    for (i, j), _ in np.ndenumerate(codes):
        ax.text(j, i, winners[i][j], ha='center', va='center', fontsize=8)
    ax.set_xticks(range(len(xs)), [str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [str(v) for v in ys])
    ax.set_xlabel(f'{x} ({AXES[x]})')
    ax.set_ylabel(f'{y} ({AXES[y]})')
    ax.set_title('Lowest mean rms acceleration within eqs. 9-10 (* none within)', fontsize=9)
    fig.tight_layout()
    wins = out / 'study_win_map.png'
    fig.savefig(wins, dpi=110)
    plt.close(fig)
    return [degradation, wins]


def _cell(mean: float, ci: float) -> str:
    if not math.isfinite(mean):
        return '-'
    return f'{mean:.3f}' + (f' ± {ci:.3f}' if math.isfinite(ci) else '')


#: The scores of the nominal table: (column, title).
NOMINAL_SCORES = (('comfort', 'comfort (acc / passive)'), ('acc_rms', 'rms acc (m/s^2)'),
                  ('travel_ratio', 'max travel / limit'), ('tire_ratio', 'rms F_dyn / bound'),
                  ('fdyn_rms', 'rms F_dyn (N)'), ('saturated_steps', 'saturated steps'))


def _nominal_table(doc: Document, rows, config: StudyConfig) -> None:
    """Each controller's mean ± standard deviation of each score at the nominal point."""
    nominal = [r for r in rows if all(r[a] == config.nominal[a] for a in AXES)]
    table = []
    for name in config.controllers:
        mine = [r for r in nominal if r['controller'] == name]
        cells = []
        for column, _ in NOMINAL_SCORES:
            mean, std, _, n = mean_ci([float(r[column]) for r in mine])
            cells.append('-' if n == 0 else f'{mean:.3f}'
                         + (f' ± {std:.3f}' if math.isfinite(std) else ''))
        table.append([name, *cells, str(len(mine))])
    doc.para('At the nominal point (' + ', '.join(f'{a} {v}' for a, v in config.nominal.items())
             + '): mean ± standard deviation over the replicates.')
    doc.table(['controller', *(title for _, title in NOMINAL_SCORES), 'runs'], table)


def atlas_section(doc: Document, rows, config: StudyConfig, figures: Sequence[Path],
                  prefix: str = '') -> None:
    """
    Return the atlas as a report section: the nominal scores, each axis, the map, the claim.

    ``rows`` carry ``comfort`` (:func:`write_report` adds it); ``prefix`` is the folder of
    the figures relative to the document (the experiment's report puts the study in
    ``study/``).
    """
    doc.heading(2, 'Robustness atlas')
    doc.para(f'{len(rows)} runs: {len(config.controllers)} controllers, {config.replicates} '
             f'replicates (road seed and plant draws) per condition, {config.duration:g} s '
             f'on an ISO 8608 road. Comfort is rms body acceleration over passive in the '
             f'same run conditions (1 = passive); mean ± 95 % CI.')
    _nominal_table(doc, rows, config)
    data = curves(rows, config, 'comfort')
    for axis, values in config.axes.items():
        doc.heading(3, f'{axis} ({AXES[axis]})')
        doc.table(['controller', *(str(v) for v in values)],
                  [[name, *(_cell(p[1], p[2]) for p in points)]
                   for name, points in data[axis].items()])
    (x, y), (xs, ys) = config.map_axes, config.map_values
    doc.heading(3, f'Which controller wins where ({y} down, {x} across)')
    doc.table([f'{y} \\ {x}', *(str(v) for v in xs)],
              [[str(vy), *line] for vy, line in zip(ys, win_map(rows, config))])
    doc.para('`*`: no controller kept the travel and tire-load limits in every run of the '
             'cell; the lowest comfort is shown.')
    claim = nn_claim(rows, config)
    if claim:
        doc.heading(3, 'Does the NN compensator handle uncertainty? (TDANNC - TDC comfort)')
        doc.table(['axis', 'value', 'paired difference', 'verdict'],
                  [[axis, str(value), _cell(mean, ci), verdict]
                   for axis, value, mean, ci, verdict in claim], align='llrl')
    captions = {'study_degradation': 'Comfort and travel along each axis (mean, 95 % CI)',
                'study_win_map': 'Which controller wins where: lowest mean rms acceleration '
                                 'within eqs. 9-10'}
    for path in figures:
        doc.image(prefix + path.name, captions.get(path.stem, path.stem))


def markdown(rows, config: StudyConfig, figures: Sequence[Path]) -> str:
    """Return ``study.md``: the atlas section alone."""
    doc = Document()
    atlas_section(doc, rows, config, figures)
    return doc.markdown()


def write_report(rows: Sequence[dict[str, Any]], config: StudyConfig,
                 out: Path) -> dict[str, Any]:
    """Figures and ``study.md`` into ``out``."""
    rows = with_comfort(rows)
    figures = _figures(rows, config, out)
    path = out / 'study.md'
    path.write_text(markdown(rows, config, figures))
    return {'markdown': path, 'figures': figures, 'rows': rows}
