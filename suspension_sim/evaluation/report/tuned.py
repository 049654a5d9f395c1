"""
The tune's tables and figures: seeds, gains, printed against tuned, and the held-out check.

``results`` are :class:`suspension_sim.app.tune.TuneResult` (or anything with their
fields); ``tune.md`` and the experiment's report print the same tables.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from suspension_sim.evaluation.report.markup import Document
from suspension_sim.evaluation.report.runs import controller_colours, controller_label


def _state(value: float, cv: float) -> str:
    return f'{value:.4f}' if cv <= 0 else f'{value:.4f} (violation {cv:.3g})'


def _gains(result: Any, which: str) -> str:
    gains = result.printed if which == 'printed' else result.gains
    names = result.searched or [k for k, v in gains.items() if isinstance(v, float)]
    return ', '.join(f'{k} {gains[k]:.4g}' + (' (at edge)' if which == 'tuned'
                                              and k in result.at_edge else '')
                     for k in names) or '-'


def tune_tables(doc: Document, results: Sequence[Any], config: Any) -> None:
    """Return the seeds, the gains and the per-road figures of a tune, printed -> tuned."""
    doc.para(f'Objective J: the mean over the tuning roads ({", ".join(config.road_names)}) '
             "of the Wk-weighted rms body acceleration over the passive car's (1 = passive), "
             'whole runs on the testbed plant (tire lift-off and bump stops). Constraints, '
             f'feasibility first, with every limit tightened by {100 * config.margin:g} %: '
             'road holding, lift-off, travel, actuator. '
             f'{len(config.seeds)} PSO seeds per controller ({", ".join(map(str, config.seeds))}),'
             f' swarms of {config.population}, at most {config.generations} generations each '
             f'({config.budget} gain sets), stopped earlier when the best has not improved '
             f'by {100 * config.stall_tolerance:g} % in {config.stall_generations} '
             'generations. A violation is the sum of the normalised constraint excesses.')
    rows = []
    for r in results:
        finals = [s.value for s in r.seeds if s.cv <= 0]
        spread = (f'{min(finals):.4f} .. {max(finals):.4f}' if finals
                  else 'none feasible' if r.seeds else '-')
        seeds = '; '.join(f'{s.seed}: {_state(s.value, s.cv)} in {s.generations} gen'
                          + (' (stalled)' if s.stalled else ' (budget)') for s in r.seeds)
        rows.append([controller_label(r.controller), _state(r.printed_value, r.printed_cv),
                     _state(r.tuned_value, r.tuned_cv), spread, seeds or '-',
                     f'{r.evaluations}', f'{r.seconds:.0f}'])
    doc.table(['controller', 'J printed', 'J tuned', 'best J over feasible seeds',
               'each seed: best J, generations', 'evaluations', 'time (s)'], rows,
              align='lrrrlrr')
    doc.para('Gains (tuned; "at edge": within 1 % of its search box, so the box may have '
             'chosen it):')
    doc.table(['controller', 'printed', 'tuned'],
              [[controller_label(r.controller), _gains(r, 'printed'), _gains(r, 'tuned')]
               for r in results])
    doc.para('Per tuning road, printed -> tuned: comfort ratio, rms F_dyn / F_static, and '
             '"limit broken" where the tuned gains break a limit (with the tuning margin).')
    roads = list(config.road_names)
    doc.table(['controller', *roads],
              [[controller_label(r.controller),
                *(f'{a:.3f} -> {b:.3f}, {fa:.2f} -> {fb:.2f}'
                  f"{'' if ok else ' (limit broken)'}"
                  for a, b, fa, fb, ok in zip(r.printed_roads['comfort'],
                                              r.tuned_roads['comfort'],
                                              r.printed_roads['fdyn_rms_ratio'],
                                              r.tuned_roads['fdyn_rms_ratio'],
                                              r.tuned_roads['feasible']))]
               for r in results])


def holdout_tables(doc: Document, holdout: Any) -> list[str]:
    """Return the held-out comparison's tables; returns :meth:`Holdout.failures`."""
    names = holdout.roads.names
    doc.para('Each cell: comfort ratio (Wk rms over passive) printed -> tuned, and the limits '
             'each set breaks (RH road holding, LO lift-off, TR travel, AC actuator); '
             '"ok" keeps every limit. Roads where the passive car breaks a limit are marked '
             'and not judged.')
    short = {'road_holding': 'RH', 'lift_off': 'LO', 'travel': 'TR', 'actuator': 'AC'}
    shown = [c for c in holdout.results if c != 'passive']
    header = ['road', 'passive car'] + [controller_label(c) for c in shown]
    rows = []
    for r, road in enumerate(names):
        passive = 'ok' if holdout.passive_feasible[r] else 'breaks a limit (not judged)'
        cells = [road, passive]
        for controller in shown:
            parts = []
            for which in ('printed', 'tuned'):
                value = holdout.comfort(controller, which)[r]
                limits = holdout.broken(controller, which, r)
                parts.append(f'{value:.3f} ' + ('ok' if not limits else
                                                '+'.join(short[x] for x in limits)))
            cells.append(' -> '.join(parts))
        rows.append(cells)
    doc.table(header, rows)
    summary = []
    for controller in shown:
        s = holdout.summary(controller)
        summary.append([controller_label(controller),
                        f"{s['printed_feasible']} / {s['passive_feasible_roads']}",
                        f"{s['tuned_feasible']} / {s['passive_feasible_roads']}",
                        f"{s['printed_mean_comfort']:.3f}", f"{s['tuned_mean_comfort']:.3f}",
                        str(s['judged_roads'])])
    doc.table(['controller', 'printed feasible', 'tuned feasible', 'printed mean comfort',
               'tuned mean comfort', 'roads both feasible'], summary, align='lrrrrr')
    failures = holdout.failures()
    if failures:
        doc.para('**The tune did not generalise:** ' + '; '.join(failures) + '.')
    else:
        doc.para('On every held-out road where the passive car keeps the limits, every '
                 "controller's tuned gains keep them too; where the printed gains also keep "
                 'them on every such road, the tuned ones are at least as comfortable on the '
                 'mean over those roads, and elsewhere they rank above the printed ones by '
                 "feasibility (the tuner's own rule).")
        better = [(c, holdout.names_where_printed_is_better(c)) for c in shown]
        better = [(c, roads) for c, roads in better if roads]
        if better:
            doc.para('Where the printed gains are the more comfortable, both keeping every '
                     'limit (the cost of one gain set for every road): '
                     + '; '.join(f'{controller_label(c)} on {", ".join(r)}'
                                 for c, r in better) + '.')
    return failures


def _axes_grid(count: int, width: float = 3.4, height: float = 2.6):
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    cols = min(count, 3)
    rows = max(math.ceil(count / cols), 1)
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False)
    return plt, fig, axes.ravel()


def convergence_figure(results: Sequence[Any], path: Path) -> Path:
    """Return ``path`` after drawing each controller's seeds (best J against evaluations)."""
    tuned = [r for r in results if r.seeds]
    plt, fig, axes = _axes_grid(max(len(tuned), 1))
    colours = controller_colours(r.controller for r in results)
    for ax, r in zip(axes, tuned):
        for seed, style in zip(r.seeds, ('-', '--', '-.', ':') * 4):
            counts = [h[0] for h in seed.history]
            values = [h[1] if h[2] <= 0 else np.nan for h in seed.history]
            ax.step(counts, values, where='post', linestyle=style,
                    color=colours[r.controller], label=f'seed {seed.seed}')
        if r.printed_cv <= 0:
            ax.axhline(r.printed_value, color='black', linestyle=':', linewidth=1.0,
                       label='printed')
        ax.set_title(controller_label(r.controller), fontsize=9)
        ax.set_xlabel('gain sets evaluated', fontsize=8)
        ax.set_ylabel('best feasible J', fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[len(tuned):]:
        ax.set_visible(False)
    fig.suptitle('Convergence of every swarm seed (a gap: no feasible candidate yet)',
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def pareto_figure(results: Sequence[Any], path: Path) -> Path:
    """Return ``path`` after drawing every law's comfort / road-holding front on one axes."""
    plt, fig, axes = _axes_grid(1, 6.4, 4.4)
    ax = axes[0]
    colours = controller_colours(r.controller for r in results)
    for r in results:
        if not r.front:
            continue
        points = sorted((p['road_holding'], p['comfort']) for p in r.front)
        ax.plot([p[0] for p in points], [p[1] for p in points], 'o-', markersize=3,
                color=colours[r.controller], label=controller_label(r.controller))
    holding = next((r.passive_road_holding for r in results), np.nan)
    ax.plot([holding], [1.0], 's', color=colours.get('passive', 'black'), label='passive')
    ax.set_xlabel('mean rms F_dyn / F_static (road holding, lower is better)')
    ax.set_ylabel('J: mean Wk comfort ratio to passive')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


__all__ = ['convergence_figure', 'holdout_tables', 'pareto_figure', 'tune_tables']
