"""
The atlas's figures: small multiples in a grid, each controller one colour in every one.

Colours come from :func:`suspension_sim.evaluation.report.runs.controller_colours` over the
study's labels in a fixed order, so a law has the colour it has in the experiment's other
figures, and a shared setting (``tdc_shared``) the same colour in every atlas figure.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np
from suspension_sim.app.study_analysis import Answer, Atlas, Claim, UNCERTAINTY_AXES
from suspension_sim.app.study_config import AXES
from suspension_sim.evaluation.criteria import load_criteria
from suspension_sim.evaluation.paired_statistics import spread_or_bimodal
from suspension_sim.evaluation.report.runs import controller_colours

#: Panels per row of every grid.
COLUMNS = 4
#: Panels of the distributions figure at most (the nominal point first).
MAX_DISTRIBUTIONS = 12


def _plt():
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _grid(plt, count: int, width: float = 3.3, height: float = 2.6):
    rows = max(1, -(-count // COLUMNS))
    cols = min(COLUMNS, max(1, count))
    fig, grid = plt.subplots(rows, cols, figsize=(width * cols, height * rows + 0.6),
                             squeeze=False)
    panels = [ax for line in grid for ax in line]
    for ax in panels[count:]:
        ax.set_visible(False)
    return fig, panels[:count]


def _legend(fig, colours: dict[str, str], labels: Sequence[str]) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=colours[n], marker='o', linestyle='-', label=n)
               for n in labels]
    fig.legend(handles=handles, loc='lower center', ncol=min(8, len(labels)), fontsize=7,
               frameon=False)


def _save(fig, path: Path, title: str) -> Path:
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    fig.savefig(path, dpi=100)
    import matplotlib.pyplot as plt
    plt.close(fig)
    return path


def curves_figure(atlas: Atlas, score: str, ylabel: str, path: Path, title: str,
                  limit: float | None = None) -> Path:
    """One panel per axis: every label's mean ``score`` with its 95 % CI along the axis."""
    plt = _plt()
    config = atlas.config
    labels = list(config.labels)
    colours = controller_colours(labels)
    fig, panels = _grid(plt, len(config.axes))
    for ax, (axis, values) in zip(panels, config.axes.items()):
        xs = np.arange(len(values))
        for k, name in enumerate(labels):
            means, halves, full = [], [], []
            for value in values:
                c = atlas.on_axis(axis, value)
                e = atlas.estimate(c, name, score)
                ok, n = atlas.feasible(c, name)
                means.append(e.mean)
                halves.append(e.half if math.isfinite(e.half) else 0.0)
                full.append(n > 0 and ok == n)
            offset = xs + 0.06 * (k - len(labels) / 2)
            ax.errorbar(offset, means, yerr=halves, color=colours[name], lw=1, capsize=2)
            # Filled: within every limit in every run; hollow: not.
            ax.scatter(offset, means, s=14, zorder=3, edgecolors=colours[name],
                       facecolors=[colours[name] if f else 'white' for f in full])
        if limit is not None:
            ax.axhline(limit, color='k', lw=0.8, ls='--')
        ax.set_xticks(xs, [f'{v:g}' if isinstance(v, float) else str(v) for v in values],
                      fontsize=7)
        ax.set_xlim(-0.5, len(values) - 0.5)
        ax.set_xlabel(f'{axis} ({AXES[axis]})', fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    _legend(fig, colours, labels)
    return _save(fig, path, title)


def win_map_figure(atlas: Atlas, found: Sequence[Answer], grid: Sequence[Sequence[str]],
                   path: Path) -> Path:
    """Draw the map grid, each cell in its winner's colour with the winner and margin."""
    plt = _plt()
    from matplotlib.colors import to_rgb

    config = atlas.config
    colours = controller_colours(config.labels)
    (x, y), (xs, ys) = config.map_axes, config.map_values
    image = np.ones((len(ys), len(xs), 3))
    fig, ax = plt.subplots(figsize=(1.6 * len(xs) + 2.0, 0.9 * len(ys) + 1.6))
    for i, vy in enumerate(ys):
        for j, vx in enumerate(xs):
            a = found[atlas.index(dict(config.nominal, **{x: vx, y: vy}))]
            if a.winner:
                image[i, j] = [0.55 + 0.45 * c for c in to_rgb(colours[a.winner])]
            text = grid[i][j] + (f'\n+{a.margin.mean:.2f}' if a.runner_up else '')
            ax.text(j, i, text, ha='center', va='center', fontsize=8)
    ax.imshow(image, aspect='auto', origin='lower')
    ax.set_xticks(range(len(xs)), [str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [f'{v:g}' if isinstance(v, float) else str(v) for v in ys])
    ax.set_xlabel(f'{x} ({AXES[x]})')
    ax.set_ylabel(f'{y} ({AXES[y]})')
    ax.set_title('Lowest mean Wk comfort within every limit; + margin over the runner-up\n'
                 '(? not sure after Holm; none: no law within every limit)', fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def claim_figure(atlas: Atlas, claims: Sequence[Claim], path: Path) -> Path | None:
    """One panel per uncertainty axis: the difference in differences with its 95 % CI."""
    axes = [a for a in UNCERTAINTY_AXES if any(c.axis == a for c in claims)]
    if not axes:
        return None
    plt = _plt()
    colours = controller_colours(atlas.config.labels)
    series = {'tuned': colours['tdc'], 'shared': colours.get('tdc_shared', '#8c564b')}
    fig, panels = _grid(plt, len(axes))
    for ax, axis in zip(panels, axes):
        values = [v for v in atlas.config.axes[axis] if v != atlas.config.nominal[axis]]
        xs = np.arange(len(values))
        for k, (setting, colour) in enumerate(series.items()):
            mine = {c.value: c.did for c in claims if c.axis == axis and c.setting == setting}
            if not mine:
                continue
            est = [mine[v] for v in values]
            ax.errorbar(xs + 0.1 * (k - 0.5), [e.mean for e in est],
                        yerr=[e.half if math.isfinite(e.half) else 0.0 for e in est],
                        color=colour, marker='o', ms=3, capsize=2, lw=1,
                        label=f'vs TDC {setting}')
        ax.axhline(0.0, color='k', lw=0.8)
        ax.set_xticks(xs, [f'{v:g}' if isinstance(v, float) else str(v) for v in values],
                      fontsize=7)
        ax.set_xlim(-0.5, len(values) - 0.5)
        ax.set_xlabel(f'{axis} ({AXES[axis]})', fontsize=8)
        ax.set_ylabel('DiD of comfort', fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    panels[0].legend(fontsize=7)
    return _save(fig, path, "TDANNC's comfort change from its nominal minus TDC's "
                            '(< 0: TDANNC degrades less; paired, 95 % CI)')


def flagged_cells(atlas: Atlas) -> list[tuple[int, str]]:
    """Conditions whose comfort is spread or bimodal for some label: (condition, why)."""
    out = []
    nominal = atlas.index(atlas.config.nominal)
    for c in range(len(atlas.conditions)):
        why = sorted({f'{name} {flag}' for name in atlas.config.labels
                      for flag in [spread_or_bimodal(
                          list(atlas.values(c, name, 'comfort').values()))] if flag})
        if why or c == nominal:
            out.append((c, ', '.join(why) or 'the nominal point'))
    out.sort(key=lambda item: item[0] != nominal)
    return out


def distributions_figure(atlas: Atlas, cells: Sequence[tuple[int, str]], path: Path) -> Path:
    """Strip plots with a box per label, for the spread or bimodal cells (nominal first)."""
    plt = _plt()
    labels = list(atlas.config.labels)
    colours = controller_colours(labels)
    shown = list(cells)[:MAX_DISTRIBUTIONS]
    fig, panels = _grid(plt, len(shown), width=3.6, height=2.8)
    for ax, (c, _) in zip(panels, shown):
        data = [list(atlas.values(c, name, 'comfort').values()) for name in labels]
        ax.boxplot([d if d else [math.nan] for d in data], positions=range(len(labels)),
                   widths=0.5, showfliers=False)
        for k, (name, values) in enumerate(zip(labels, data)):
            # A fixed spread along x (no random jitter: the figure is reproducible).
            jitter = np.linspace(-0.18, 0.18, len(values)) if len(values) > 1 else [0.0]
            ax.scatter(k + np.asarray(jitter), values, s=6, color=colours[name], zorder=3)
        ax.set_xticks(range(len(labels)), labels, rotation=60, fontsize=6)
        ax.set_title(atlas.label(c), fontsize=7)
        ax.set_ylabel('comfort (Wk / passive)', fontsize=7)
        ax.tick_params(labelsize=6)
        ax.grid(True, axis='y', alpha=0.3)
    return _save(fig, path, 'Comfort of every road seed where a cell is spread or bimodal')


def write_figures(atlas: Atlas, found: Sequence[Answer], claims: Sequence[Claim],
                  grid: Sequence[Sequence[str]], out: Path) -> list[Path]:
    """Every atlas figure into ``out``; their paths."""
    model = atlas.config.study_model
    holding, holding_title = model.road_holding
    limited = model.road_holding_limited
    figures = [
        curves_figure(atlas, 'comfort', model.comfort_label, out / 'study_degradation.png',
                      'Comfort along each axis (mean, 95 % CI; hollow: a limit broken in '
                      'some run)'),
        curves_figure(atlas, holding, holding_title, out / 'study_road_holding.png',
                      'Road holding along each axis (mean, 95 % CI'
                      + ('; dashed: the limit)' if limited else ')'),
                      limit=load_criteria().fdyn_rms_ratio_max if limited else None),
        win_map_figure(atlas, found, grid, out / 'study_win_map.png'),
    ]
    claim = claim_figure(atlas, claims, out / 'study_nn_claim.png')
    if claim is not None:
        figures.append(claim)
    figures.append(distributions_figure(atlas, flagged_cells(atlas),
                                        out / 'study_distributions.png'))
    return figures


__all__ = ['claim_figure', 'curves_figure', 'distributions_figure', 'flagged_cells',
           'win_map_figure', 'write_figures']
