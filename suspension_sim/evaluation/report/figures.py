"""
The report's figures (the paper's Figs. 4-13 and a sprung-mass study), as PNG files.

- ``fig_bump_time.png``, ``fig_bump_plus25_time.png``: body acceleration, suspension
  deflection and dynamic tire load on the bump (Figs. 4-6), the +25 % bump with its limits;
- ``fig_sine_time.png``, ``fig_random_time.png``: body acceleration (Figs. 7-8);
- ``fig_sine_fft.png``, ``fig_random_fft.png``: FFT magnitude 0-10 Hz (Figs. 9-10);
- ``fig_gains_<scenario>.png``: spider charts of the performance gains (Figs. 11-13);
- ``fig_mass_study.png``: runs at other than nominal sprung mass beside the nominal ones.

A figure whose runs are absent is skipped, with the reason. Only this module imports
matplotlib.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import re
from typing import Callable, Mapping, Sequence

import matplotlib

# Files only, no display: the report is written on headless machines (CI, a robot).
matplotlib.use('Agg')
from matplotlib.colors import to_hex, to_rgb  # noqa: E402  (after the backend is chosen)
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
import numpy as np  # noqa: E402

from suspension_sim.evaluation.record import RunRecord  # noqa: E402
from suspension_sim.evaluation.report.runs import (  # noqa: E402
    common_limit, gains_of, mass_label, NOMINAL, run_labels, SCENARIO_ORDER, SCENARIO_TITLES,
    with_nominal)
from suspension_sim.evaluation.scores import (  # noqa: E402
    acceleration_spectrum, sampling_rate)

#: The paper's figure numbers of each spider chart.
GAIN_FIGURES = {'bump': 'Fig. 11', 'sine': 'Fig. 12', 'random_d': 'Fig. 13'}

MASS_STYLES = {'nominal': '-', 'heavy': '--', 'ramp': '-.'}

#: The spider-chart axes (gain names) and their labels; ``acc_min`` gains compare magnitudes.
SPIDER_AXES = {'acc_max': 'max acc', 'acc_rms': 'rms acc', 'acc_min': '|min acc|',
               'defl_max': 'max defl', 'defl_std': 'std defl', 'fdyn_max': 'max F_dyn',
               'fdyn_rms': 'rms F_dyn'}
#: Gains below this are drawn on it (marked): one run far worse than passive would
#: otherwise squeeze every other polygon into the centre.
GAIN_FLOOR = -1.0

DPI = 110
#: Time span of the bump figures (s), as the paper's Figs. 4-6.
BUMP_SPAN = (0.0, 1.5)
#: Detail span of the sine and random time figures (s): 10 s of 13 Hz wheel hop is a blur.
DETAIL_SPAN = (2.0, 4.0)
FFT_MAX = 10.0

#: Time-figure panels: channel, axis label, scale from SI to the plotted unit, relative
#: height (the sprung mass needs less room than a response).
_ACC = ('body_acceleration', 'body acceleration (m/s$^2$)', 1.0, 1.0)
_DEFL = ('deflection', 'suspension deflection (mm)', 1e3, 1.0)
_FDYN = ('tire_load', 'dynamic tire load (N)', 1.0, 1.0)
_MASS = ('sprung_mass', 'sprung mass (kg)', 1.0, 0.5)


@dataclass
class Figures:
    """
    The figures drawn (paths), where the report shows them and those skipped.

    ``placed`` maps a scenario (``''`` for the mass study) to its (file name, caption)s;
    ``skipped`` maps a file name to the reason.
    """

    out: Path
    paths: list[str] = field(default_factory=list)
    placed: dict[str, list[tuple[str, str]]] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)

    def draw(self, filename: str, section: str, runs: Sequence[RunRecord], absent: str,
             caption: str, draw: Callable[[Path, Sequence[RunRecord]], str]):
        """Draw one figure of ``runs`` into ``out``, or skip it with ``absent`` if none."""
        if not runs:
            self.skipped[filename] = absent
            return
        self.paths.append(draw(self.out / filename, runs))
        self.placed.setdefault(section, []).append((filename, caption))


def draw_figures(out: Path, by_road: Mapping[str, Sequence[RunRecord]],
                 nominal: Sequence[RunRecord], study: Sequence[RunRecord],
                 colours: Mapping[str, str]) -> Figures:
    """Every figure of the report, in the order the report lists them."""
    figures = Figures(out)
    _road_figures(figures, by_road, colours)
    _gain_figures(figures, by_road, colours)
    bumpy = any('bump' in run.scenario for run in with_nominal(study, nominal))
    figures.draw('fig_mass_study.png', '', study, 'no runs at other than nominal mass',
                 'Sprung-mass study: body acceleration, suspension deflection and sprung mass, '
                 'one column per controller (line style and shade: mass).',
                 lambda p, r: _mass_figure(p, with_nominal(r, nominal),
                                           BUMP_SPAN if bumpy else None,
                                           'Sprung-mass uncertainty (line style and shade: mass)',
                                           colours))
    return figures


def _road(figures: Figures, filename: str, scenario: str,
          by_road: Mapping[str, Sequence[RunRecord]], caption: str, draw):
    figures.draw(filename, scenario, by_road.get(scenario), f'no runs on {scenario!r}',
                 caption, draw)


def _road_figures(figures: Figures, by_road: Mapping[str, Sequence[RunRecord]],
                  colours: Mapping[str, str]):
    """Return the time responses and spectra of Figs. 4-10."""
    _road(figures, 'fig_bump_time.png', 'bump', by_road,
          'Bump road: body acceleration, suspension deflection and dynamic tire load '
          '(paper Figs. 4-6).',
          lambda p, r: _time_figure(p, r, (_ACC, _DEFL, _FDYN), BUMP_SPAN,
                                    'Bump road (paper Figs. 4-6)', colours))
    plus25 = by_road.get('bump_plus25') or []
    limits = {}
    travel = common_limit(plus25, 'travel_limit')
    static = common_limit(plus25, 'static_wheel_load')
    if travel is not None:
        limits['deflection'] = (travel, f'travel limit {1e3 * travel:g} mm')
    if static is not None:
        limits['tire_load'] = (static, f'static wheel load {static:.0f} N')
    _road(figures, 'fig_bump_plus25_time.png', 'bump_plus25', by_road,
          'Bump road +25 %: the same signals, with the travel limit and the static wheel '
          'load (dashed).',
          lambda p, r: _time_figure(p, r, (_ACC, _DEFL, _FDYN), BUMP_SPAN,
                                    'Bump road +25 % (paper section 4.4)', colours, limits))
    _road(figures, 'fig_sine_time.png', 'sine', by_road,
          'Sine road: body acceleration (paper Fig. 7).',
          lambda p, r: _road_time_figure(p, r, 'Sine road (paper Fig. 7)', colours))
    _road(figures, 'fig_random_time.png', 'random_d', by_road,
          'Random road (class D): body acceleration (paper Fig. 8).',
          lambda p, r: _road_time_figure(p, r, 'Random road, class D (paper Fig. 8)',
                                         colours))
    _road(figures, 'fig_sine_fft.png', 'sine', by_road,
          'Sine road: FFT magnitude of the body acceleration, 0-10 Hz (paper Fig. 9).',
          lambda p, r: _fft_figure(p, r, 'Sine road: FFT of body acceleration (paper Fig. 9)',
                                   colours))
    _road(figures, 'fig_random_fft.png', 'random_d', by_road,
          'Random road: FFT magnitude of the body acceleration, 0-10 Hz (paper Fig. 10).',
          lambda p, r: _fft_figure(p, r,
                                   'Random road: FFT of body acceleration (paper Fig. 10)',
                                   colours))


def _gain_figures(figures: Figures, by_road: Mapping[str, Sequence[RunRecord]],
                  colours: Mapping[str, str]):
    """Return a spider chart per road, of the runs with gains (Figs. 11-13)."""
    for scenario in list(SCENARIO_ORDER) + [s for s in by_road if s not in SCENARIO_ORDER]:
        filename = f'fig_gains_{_safe(scenario)}.png'
        with_gains = [run for run in by_road.get(scenario, []) if gains_of(run)]
        if scenario in by_road and not with_gains:
            figures.skipped[filename] = f'no performance gains on {scenario!r}'
            continue
        where = f' (paper {GAIN_FIGURES[scenario]})' if scenario in GAIN_FIGURES else ''
        name = SCENARIO_TITLES.get(scenario, scenario)
        _road(figures, filename, scenario, by_road,
              f'{name}: performance gains against passive{where}; '
              f'gains below {100 * GAIN_FLOOR:.0f} % are drawn at the centre (x); a missing '
              'gain leaves a gap.',
              lambda p, r, name=name, where=where: _spider_figure(
                  p, [run for run in r if gains_of(run)],
                  f'Performance gains against passive{where}\n{name}', colours))


def _safe(name: str) -> str:
    """Return a scenario label as a file-name part."""
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', name)


def _span_mask(t: np.ndarray, span: tuple[float, float] | None) -> np.ndarray:
    if span is None:
        return np.ones(t.shape, dtype=bool)
    return (t >= span[0] - 1e-9) & (t <= span[1] + 1e-9)


def _save(fig: Figure, path: Path) -> str:
    fig.savefig(path, dpi=DPI)
    return str(path)


def _top_legend(ax, columns: int = 7):
    """One legend just above the top panel, where it never hides a line."""
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(handles, labels, loc='lower center', bbox_to_anchor=(0.5, 1.0),
              ncol=min(columns, len(labels)), fontsize='small', frameon=False)


def _shade(colour: str, mass: str) -> str:
    """Return the controller's colour, darker for the heavy and lighter for other masses."""
    rgb = np.array(to_rgb(colour))
    if mass == NOMINAL:
        return to_hex(rgb)
    if mass == 'heavy':
        return to_hex(rgb * 0.55)
    return to_hex(rgb + (1.0 - rgb) * 0.4)


def _spectrum(run: RunRecord) -> tuple[np.ndarray, np.ndarray]:
    """
    FFT magnitude of the body acceleration over the scoring window, 0-10 Hz.

    As the bag scoring computes it. Empty when the window is not uniformly sampled (a
    recorded run that lost states): the run still gets its tables and time figures.
    """
    mask = run.window_mask()
    try:
        return acceleration_spectrum(run['body_acceleration'][mask],
                                     sampling_rate(run.t[mask]), FFT_MAX)
    except ValueError:
        return np.empty(0), np.empty(0)


def _time_figure(path: Path, runs: Sequence[RunRecord], panels, span, title: str,
                 colours: Mapping[str, str],
                 limits: Mapping[str, tuple[float, str]] | None = None,
                 height: float = 2.6) -> str:
    """
    Stacked panels sharing the time axis, one line per run.

    ``limits`` maps a channel to (value in SI, label): drawn dashed at +/- value.
    """
    ratios = [panel[3] for panel in panels]
    fig = Figure(figsize=(9.0, 1.2 + height * sum(ratios)), layout='constrained')
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False,
                        height_ratios=ratios)[:, 0]
    labels = run_labels(runs)
    for ax, (channel, ylabel, scale, _) in zip(axes, panels):
        for run, label in zip(runs, labels):
            mask = _span_mask(run.t, span)
            ax.plot(run.t[mask], run[channel][mask] * scale, label=label,
                    color=colours[run.controller],
                    lw=1.6 if run.controller == 'passive' else 1.2)
        limit = (limits or {}).get(channel)
        if limit is not None:
            value, text = limit
            for sign in (1, -1):
                ax.axhline(sign * value * scale, color='black', ls='--', lw=1.0)
            ax.text(0.99, value * scale, f'+/- {text}', transform=ax.get_yaxis_transform(),
                    ha='right', va='bottom', fontsize='small')
            ax.margins(y=0.08)
        if channel != 'sprung_mass':
            ax.axhline(0.0, color='#999999', lw=0.6, zorder=0)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('time (s)')
    if span is not None:
        axes[-1].set_xlim(*span)
    fig.suptitle(title)
    _top_legend(axes[0])
    return _save(fig, path)


def _mass_figure(path: Path, runs: Sequence[RunRecord], span, title: str,
                 colours: Mapping[str, str]) -> str:
    """One column per controller; rows acceleration, deflection, sprung mass; a line per mass."""
    controllers = list(dict.fromkeys(run.controller for run in runs))
    panels = (_ACC, _DEFL, _MASS)
    fig = Figure(figsize=(4.6 * len(controllers) + 0.8, 7.4), layout='constrained')
    axes = fig.subplots(len(panels), len(controllers), sharex=True, sharey='row',
                        squeeze=False, height_ratios=[panel[3] for panel in panels])
    for column, controller in enumerate(controllers):
        mine = [run for run in runs if run.controller == controller]
        for row, (channel, ylabel, scale, _) in enumerate(panels):
            ax = axes[row, column]
            for run, label in zip(mine, run_labels(mine, with_mass=True)):
                mask = _span_mask(run.t, span)
                mass = mass_label(run)
                ax.plot(run.t[mask], run[channel][mask] * scale,
                        MASS_STYLES.get(mass, ':'), label=label,
                        color=_shade(colours[controller], mass),
                        lw=1.5 if mass == NOMINAL else 1.1)
            if channel != 'sprung_mass':
                ax.axhline(0.0, color='#999999', lw=0.6, zorder=0)
            ax.grid(True, alpha=0.3)
            if column == 0:
                ax.set_ylabel(ylabel)
        axes[-1, column].set_xlabel('time (s)')
        if span is not None:
            axes[-1, column].set_xlim(*span)
        _top_legend(axes[0, column], 3)
    fig.suptitle(title)
    return _save(fig, path)


def _road_time_figure(path: Path, runs: Sequence[RunRecord], title: str,
                      colours: Mapping[str, str]) -> str:
    """Body acceleration over the whole run and over a detail span below it."""
    end = max(float(run.t[-1]) for run in runs)
    spans = [(None, 'time (s): whole run')]
    if end > DETAIL_SPAN[1]:
        spans.append((DETAIL_SPAN, f'time (s): detail {DETAIL_SPAN[0]:g}-{DETAIL_SPAN[1]:g} s'))
    fig = Figure(figsize=(9.0, 1.2 + 2.6 * len(spans)), layout='constrained')
    axes = fig.subplots(len(spans), 1, squeeze=False)[:, 0]
    labels = run_labels(runs)
    for ax, (span, xlabel) in zip(axes, spans):
        for run, label in zip(runs, labels):
            mask = _span_mask(run.t, span)
            ax.plot(run.t[mask], run['body_acceleration'][mask], label=label,
                    color=colours[run.controller], lw=0.8 if span is None else 1.3)
        ax.set_xlim(*(span or (0.0, end)))
        ax.set_ylabel('body acceleration (m/s$^2$)')
        ax.set_xlabel(xlabel)
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    _top_legend(axes[0])
    return _save(fig, path)


def _fft_figure(path: Path, runs: Sequence[RunRecord], title: str,
                colours: Mapping[str, str]) -> str:
    """FFT magnitude of the body acceleration, 0-10 Hz, one line per run."""
    fig = Figure(figsize=(9.0, 4.6), layout='constrained')
    ax = fig.subplots()
    for run, label in zip(runs, run_labels(runs)):
        ax.plot(*_spectrum(run), label=label, color=colours[run.controller],
                lw=1.6 if run.controller == 'passive' else 1.2)
    # ISO 2631 (as the paper cites it): the 4-10 Hz band matters most for comfort.
    ax.axvspan(4.0, FFT_MAX, color='#f0e0c0', alpha=0.35, lw=0, label='4-10 Hz (ISO 2631)')
    ax.set_xlim(0.0, FFT_MAX)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel('frequency (Hz)')
    ax.set_ylabel('FFT magnitude of body acceleration (m/s$^2$)')
    ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    _top_legend(ax)
    return _save(fig, path)


def _spider_figure(path: Path, runs: Sequence[RunRecord], title: str,
                   colours: Mapping[str, str]) -> str:
    """Radar chart of the gains on :data:`SPIDER_AXES`, radial range GAIN_FLOOR..1."""
    names = list(SPIDER_AXES)
    angles = np.linspace(0.0, 2 * math.pi, len(names), endpoint=False)
    closed = np.append(angles, angles[0])
    fig = Figure(figsize=(8.4, 6.4), layout='constrained')
    ax = fig.add_subplot(projection='polar')
    ax.set_theta_offset(math.pi / 2)
    ax.set_theta_direction(-1)
    clipped_any = False
    for run, label in zip(runs, run_labels(runs)):
        gains = np.array([float(gains_of(run).get(name, math.nan)) for name in names])
        clipped = gains < GAIN_FLOOR
        clipped_any |= bool(clipped.any())
        r = np.clip(gains, GAIN_FLOOR, 1.0)
        colour = colours[run.controller]
        ax.plot(closed, np.append(r, r[0]), '-o', color=colour, lw=1.6, ms=3.5, label=label)
        ax.fill(closed, np.append(r, r[0]), color=colour, alpha=0.06)
        if clipped.any():
            ax.plot(angles[clipped], r[clipped], 'x', color=colour, ms=11, mew=2.5)
    ring = np.linspace(0.0, 2 * math.pi, 361)
    ax.plot(ring, np.zeros_like(ring), color='black', lw=1.4, ls='--', label='passive (0 %)')
    ax.set_ylim(GAIN_FLOOR, 1.0)
    ticks = np.arange(GAIN_FLOOR, 1.0 + 1e-9, 0.5)
    ax.set_yticks(ticks)
    ax.set_yticklabels([f'{100 * v:.0f} %' for v in ticks], fontsize='small',
                       bbox={'facecolor': 'white', 'edgecolor': 'none', 'alpha': 0.7,
                             'pad': 1})
    ax.set_rlabel_position(180 / len(names))
    ax.set_xticks(angles)
    ax.set_xticklabels([SPIDER_AXES[name] for name in names])
    ax.grid(True, alpha=0.5)
    handles, labels = ax.get_legend_handles_labels()
    if clipped_any:
        handles.append(Line2D([], [], color='black', marker='x', ls='', ms=9, mew=2))
        labels.append(f'below {100 * GAIN_FLOOR:.0f} % (clipped)')
    fig.legend(handles, labels, loc='outside right center', fontsize='small')
    fig.suptitle(title)
    return _save(fig, path)
