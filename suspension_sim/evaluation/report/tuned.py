"""
The tuned comparison: what each controller does with tuned gains beside its printed ones.

Two tables come from a tune (one row per controller: the objective with the printed and
the tuned gains, and the per-road comfort ratios), and one table per road from
:func:`~suspension_sim.evaluation.gain_comparison.compare_gains`: comfort, travel, tire
load and actuator effort with both gain sets, the limits judged, and the comfort ranking
within the limits both ways. ``tune.md`` and the experiment's report print the same tables.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

from suspension_sim.evaluation.gain_comparison import comfort_ranking, GainPair
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.report.runs import controller_label, SCENARIO_TITLES

#: The scores of the per-road table: (score, column title, decimals).
COLUMNS = (('acc_rms', 'rms acc (m/s^2)', 3), ('defl_max', 'max travel (m)', 4),
           ('fdyn_rms', 'rms F_dyn (N)', 1), ('force_rms', 'rms force (N)', 1),
           ('force_max', 'peak force (N)', 1))


def _changed_gains(result: Any) -> str:
    return ', '.join(f'{k} {v:.4g}' for k, v in result.gains.items()
                     if isinstance(v, float) and v != result.printed.get(k)) or '-'


def tune_tables(doc: Document, results: Sequence[Any], roads: Sequence[str]) -> None:
    """
    Return the objective and per-road comfort ratios of a tune, printed against tuned.

    ``results`` are :class:`suspension_sim.app.tune.TuneResult` (or anything with their
    fields): ``controller``, ``printed_value``, ``tuned_value``, ``evaluations``,
    ``seconds``, ``gains``, ``printed``, ``printed_ratios`` and ``tuned_ratios``.
    """
    doc.table(['controller', 'objective, printed gains', 'objective, tuned',
               'evaluations', 'time (s)', 'tuned gains'],
              [[controller_label(r.controller), f'{r.printed_value:.4g}', f'{r.tuned_value:.4g}',
                str(r.evaluations), f'{r.seconds:.0f}', _changed_gains(r)] for r in results],
              align='lrrrrl')
    doc.para('rms body acceleration over the passive one, per tuning road '
             '(printed -> tuned; 1 = passive):')
    doc.table(['controller', *roads],
              [[controller_label(r.controller), *(f'{a:.3f} -> {b:.3f}' for a, b in zip(
                  r.printed_ratios['comfort'], r.tuned_ratios['comfort']))]
               for r in results])


def _cell(pair: GainPair, name: str, digits: int) -> str:
    before, after = pair.printed.get(name), pair.tuned.get(name)
    if not pair.changed:
        return f'{before:.{digits}f}'
    return f'{before:.{digits}f} -> {after:.{digits}f}'


def _limits(pair: GainPair) -> str:
    def word(which):
        return 'ok' if pair.within_limits(which) else 'VIOLATED'
    return word('printed') if not pair.changed else f'{word("printed")} -> {word("tuned")}'


def road_table(doc: Document, scenario: str, pairs: Sequence[GainPair]) -> None:
    """One road: every controller's scores printed -> tuned, the limits, the rankings."""
    doc.heading(3, SCENARIO_TITLES.get(scenario, scenario))
    doc.table(['controller', *(title for _, title, _ in COLUMNS), 'eqs. 9-10'],
              [[controller_label(p.controller),
                *(_cell(p, name, digits) for name, _, digits in COLUMNS), _limits(p)]
               for p in pairs], align='l' + 'r' * len(COLUMNS) + 'l')
    for which in ('printed', 'tuned'):
        ranking = comfort_ranking(pairs, which)
        outside = [controller_label(p.controller) for p in pairs
                   if not p.within_limits(which)]
        doc.para(f'Comfort ranking within the limits, {which} gains: '
                 + (' < '.join(controller_label(c) for c in ranking) or 'none')
                 + (f' (outside a limit: {", ".join(outside)})' if outside else '') + '.')


def tuned_section(doc: Document, results: Sequence[Any], settings: Mapping[str, Any],
                  comparison: Mapping[str, Sequence[GainPair]],
                  figure: str | None = None) -> None:
    """
    Return the report section "Tuned gains beside the printed ones".

    ``settings``: ``objective``, ``roads``, ``budget``, ``population`` and ``seed`` of the
    tune; ``figure``: the convergence figure's path relative to the report.
    """
    doc.heading(2, 'Tuned gains beside the printed ones')
    doc.para(f'Every controller tuned by particle swarm (pymoo PSO) on the same roads '
             f'({", ".join(settings["roads"])}), with the same budget ({settings["budget"]} '
             f'gain sets, swarms of {settings["population"]}) and seed ({settings["seed"]}), '
             f'its printed gains one particle of the first swarm; objective '
             f'`{settings["objective"]}` (weighted rms body acceleration over passive, plus '
             f'penalties for breaking the travel and tire-load limits; lower is better).')
    tune_tables(doc, results, settings['roads'])
    doc.para("Per road, the experiment's roads in-process (`simulate`, which the node graph "
             'equals: see the head of the report), printed -> tuned. What the tuned gains '
             'cost is in the same row: travel (limit of eq. 10), rms dynamic tire load (bound of '
             "eq. 9: the static wheel load), and the actuator's rms and peak force.")
    for scenario, pairs in comparison.items():
        road_table(doc, scenario, pairs)
    if figure:
        doc.image(figure, 'Best objective against evaluations for every controller (dotted: '
                          'its printed gains)')


__all__ = ['COLUMNS', 'road_table', 'tune_tables', 'tuned_section']
