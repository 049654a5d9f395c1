"""
The report's figures (the paper's Figs. 3-13 and beyond), as PNG files.

- ``fig_bump_time.png``, ``fig_bump_plus25_time.png``: body acceleration, suspension
  deflection and dynamic tire load over the whole run (Figs. 4-6), the scoring window
  shaded, the travel limit and the static wheel load drawn;
- ``fig_sine_time.png``, ``fig_random_time.png``: body acceleration (Figs. 7-8);
- ``fig_random_road.png``: the random road and its PSD against the ISO 8608 class
  (Fig. 3, :mod:`.spectra`);
- ``fig_sine_fft.png``, ``fig_random_fft.png``: FFT magnitude 0-10 Hz (Figs. 9-10) beside
  the Welch PSD up to 25 Hz (:mod:`.spectra`);
- ``fig_<scenario>_actuator.png``: actuator force and power, saturation marked
  (:mod:`.actuator`);
- ``fig_gains_<scenario>.png``: spider charts of the performance gains (Figs. 11-13),
  each axis normalised (:func:`spider_radius`);
- ``fig_mass_study.png``: the bump at heavy and ramped mass beside the nominal runs.

A figure whose runs are absent is skipped, with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import re
from typing import Callable, Mapping, Sequence

from matplotlib.colors import to_hex, to_rgb
from matplotlib.figure import Figure
import numpy as np
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.report import actuator, spectra
from suspension_sim.evaluation.report.canvas import (limit_lines, save, shade_window, span_mask,
                                                     top_legend)
from suspension_sim.evaluation.report.runs import (common_limit, gains_of, mass_label, NOMINAL,
                                                   run_labels, SCENARIO_ORDER, SCENARIO_TITLES,
                                                   with_nominal)
from suspension_sim.evaluation.scores import sampling_rate, welch_psd

#: The paper's figure numbers of each spider chart.
GAIN_FIGURES = {'bump': 'Fig. 11', 'sine': 'Fig. 12', 'random_d': 'Fig. 13'}

#: Channels the actuator figure needs.
ACTUATOR_CHANNELS = ('applied_force', 'body_velocity', 'wheel_velocity')

MASS_STYLES = {'nominal': '-', 'heavy': '--', 'ramp': '-.'}

#: The spider-chart axes (gain names) and their labels; ``acc_min`` gains compare magnitudes.
SPIDER_AXES = {'acc_max': 'max acc', 'acc_rms': 'rms acc', 'acc_min': '|min acc|',
               'defl_max': 'max defl', 'defl_std': 'std defl', 'fdyn_max': 'max F_dyn',
               'fdyn_rms': 'rms F_dyn'}

#: Detail span of the sine and random time figures (s): 10 s of 13 Hz wheel hop is a blur.
DETAIL_SPAN = (2.0, 4.0)

#: Time-figure panels: channel, axis label, scale from SI to the plotted unit, relative
#: height (the sprung mass needs less room than a response).
_ACC = ('body_acceleration', 'body acceleration (m/s$^2$)', 1.0, 1.0)
_DEFL = ('deflection', 'suspension deflection (mm)', 1e3, 1.0)
_FDYN = ('tire_load', 'dynamic tire load (N)', 1.0, 1.0)
_MASS = ('sprung_mass', 'sprung mass (kg)', 1.0, 0.5)
_FORCE = ('applied_force', 'actuator force (N)', 1.0, 1.0)
_ROAD = ('road_height', 'road height (mm)', 1e3, 0.6)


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
    for scenario, runs in by_road.items():
        forced = [run for run in runs if all(name in run.channels for name in ACTUATOR_CHANNELS)]
        figures.draw(f'fig_{_safe(scenario)}_actuator.png', scenario, forced,
                     f'no run on {scenario!r} records the force and both velocities',
                     f'{SCENARIO_TITLES.get(scenario, scenario)}: ' + actuator.CAPTION,
                     lambda p, r: actuator.actuator_figure(p, r, colours))
    _gain_figures(figures, by_road, colours)
    bump_study = [run for run in study if run.scenario == 'bump']
    figures.draw('fig_mass_study.png', '', bump_study, 'no bump runs at other than nominal mass',
                 'Sprung-mass study on the bump: body acceleration, suspension deflection and '
                 'sprung mass over the whole run, the scoring window shaded, one column per '
                 'controller (line style and shade: mass). The other roads are in the table.',
                 lambda p, r: _mass_figure(p, with_nominal(r, nominal),
                                           'Sprung-mass uncertainty, bump road (line style and '
                                           'shade: mass)', colours))
    return figures


def _road(figures: Figures, filename: str, scenario: str,
          by_road: Mapping[str, Sequence[RunRecord]], caption: str, draw):
    figures.draw(filename, scenario, by_road.get(scenario), f'no runs on {scenario!r}',
                 caption, draw)


def _road_figures(figures: Figures, by_road: Mapping[str, Sequence[RunRecord]],
                  colours: Mapping[str, str]):
    """Return the time responses and spectra of Figs. 4-10."""
    for scenario, name, title in (('bump', 'fig_bump_time.png', 'Bump road (paper Figs. 4-6)'),
                                  ('bump_plus25', 'fig_bump_plus25_time.png',
                                   'Bump road +25 % (paper section 4.4)')):
        limits = _limits(by_road.get(scenario) or [])
        _road(figures, name, scenario, by_road,
              f'{SCENARIO_TITLES[scenario]}: body acceleration, suspension deflection and '
              'dynamic tire load over the whole run (paper Figs. 4-6 stop at 1.5 s); shaded: '
              'the scoring window; dashed: the travel limit and the static wheel load.',
              lambda p, r, title=title, limits=limits: _time_figure(
                  p, r, (_ACC, _DEFL, _FDYN), title, colours, limits))
    _road(figures, 'fig_sine_time.png', 'sine', by_road,
          'Sine road: body acceleration (paper Fig. 7).',
          lambda p, r: _road_time_figure(p, r, 'Sine road (paper Fig. 7)', colours))
    _road(figures, 'fig_random_time.png', 'random_d', by_road,
          'Random road (class D): body acceleration (paper Fig. 8).',
          lambda p, r: _road_time_figure(p, r, 'Random road, class D (paper Fig. 8)',
                                         colours))
    _road(figures, 'fig_random_road.png', 'random_d', by_road,
          spectra.ROAD_CAPTION, lambda p, r: spectra.road_figure(p, r[0]))
    for scenario, name, fig in (('sine', 'fig_sine_fft.png', 'Fig. 9'),
                                ('random_d', 'fig_random_fft.png', 'Fig. 10')):
        _road(figures, name, scenario, by_road,
              f'{SCENARIO_TITLES[scenario]}: ' + spectra.FFT_CAPTION.format(fig=fig),
              lambda p, r, scenario=scenario, fig=fig: spectra.fft_figure(
                  p, r, f'{SCENARIO_TITLES[scenario]}: body acceleration spectra '
                  f'(paper {fig} left)', colours))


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
              f'{name}: performance gains against passive{where}. ' + SPIDER_NORMALISATION,
              lambda p, r, name=name, where=where: _spider_figure(
                  p, [run for run in r if gains_of(run)],
                  f'Performance gains against passive{where}\n{name}', colours))


def _safe(name: str) -> str:
    """Return a scenario label as a file-name part."""
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', name)


def _limits(runs: Sequence[RunRecord]) -> dict[str, tuple[float, str]]:
    """Return the travel limit and static wheel load the runs agree on, as time-figure limits."""
    limits = {}
    travel = common_limit(runs, 'travel_limit')
    static = common_limit(runs, 'static_wheel_load')
    if travel is not None:
        limits['deflection'] = (travel, f'travel limit {1e3 * travel:g} mm')
    if static is not None:
        limits['tire_load'] = (static, f'static wheel load {static:.0f} N')
    return limits


def _shade(colour: str, mass: str) -> str:
    """Return the controller's colour, darker for the heavy and lighter for other masses."""
    rgb = np.array(to_rgb(colour))
    if mass == NOMINAL:
        return to_hex(rgb)
    if mass == 'heavy':
        return to_hex(rgb * 0.55)
    return to_hex(rgb + (1.0 - rgb) * 0.4)


def _time_figure(path: Path, runs: Sequence[RunRecord], panels, title: str,
                 colours: Mapping[str, str],
                 limits: Mapping[str, tuple[float, str]] | None = None,
                 height: float = 2.6) -> str:
    """
    Stacked panels over the whole run sharing the time axis, one line per run.

    The scoring window is shaded; ``limits`` maps a channel to (value in SI, label), drawn
    dashed at +/- value.
    """
    ratios = [panel[3] for panel in panels]
    fig = Figure(figsize=(9.0, 1.2 + height * sum(ratios)), layout='constrained')
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False,
                        height_ratios=ratios)[:, 0]
    labels = run_labels(runs)
    for i, (ax, (channel, ylabel, scale, _)) in enumerate(zip(axes, panels)):
        shade_window(ax, runs[0], label=i == 0)
        for run, label in zip(runs, labels):
            ax.plot(run.t, run[channel] * scale, label=label, color=colours[run.controller],
                    lw=1.6 if run.controller == 'passive' else 1.1)
        limit = (limits or {}).get(channel)
        if limit is not None:
            limit_lines(ax, limit[0], limit[1], scale)
            ax.margins(y=0.08)
        if channel != 'sprung_mass':
            ax.axhline(0.0, color='#999999', lw=0.6, zorder=0)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('time (s)')
    axes[-1].set_xlim(0.0, max(float(run.t[-1]) for run in runs))
    fig.suptitle(title)
    top_legend(axes[0])
    return save(fig, path)


def _mass_figure(path: Path, runs: Sequence[RunRecord], title: str,
                 colours: Mapping[str, str]) -> str:
    """One column per controller; rows acceleration, deflection, sprung mass; a line per mass."""
    controllers = list(dict.fromkeys(run.controller for run in runs))
    panels = (_ACC, _DEFL, _MASS)
    fig = Figure(figsize=(3.2 * len(controllers) + 0.8, 7.4), layout='constrained')
    axes = fig.subplots(len(panels), len(controllers), sharex=True, sharey='row',
                        squeeze=False, height_ratios=[panel[3] for panel in panels])
    for column, controller in enumerate(controllers):
        mine = [run for run in runs if run.controller == controller]
        for row, (channel, ylabel, scale, _) in enumerate(panels):
            ax = axes[row, column]
            shade_window(ax, mine[0])
            for run, label in zip(mine, run_labels(mine, with_mass=True)):
                mass = mass_label(run)
                ax.plot(run.t, run[channel] * scale, MASS_STYLES.get(mass, ':'), label=label,
                        color=_shade(colours[controller], mass),
                        lw=1.4 if mass == NOMINAL else 1.0)
            if channel != 'sprung_mass':
                ax.axhline(0.0, color='#999999', lw=0.6, zorder=0)
            ax.grid(True, alpha=0.3)
            if column == 0:
                ax.set_ylabel(ylabel)
        axes[-1, column].set_xlabel('time (s)')
        axes[-1, column].set_xlim(0.0, max(float(run.t[-1]) for run in mine))
        top_legend(axes[0, column], 1)
    fig.suptitle(title)
    return save(fig, path)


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
            mask = span_mask(run.t, span)
            ax.plot(run.t[mask], run['body_acceleration'][mask], label=label,
                    color=colours[run.controller], lw=0.8 if span is None else 1.3)
        ax.set_xlim(*(span or (0.0, end)))
        ax.set_ylabel('body acceleration (m/s$^2$)')
        ax.set_xlabel(xlabel)
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    top_legend(axes[0])
    return save(fig, path)


def spider_radius(gains: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """
    Radii of the spider chart: each axis scaled to its own largest change.

    ``gains`` (runs x axes) are eq. 11's ``1 - |obj| / |obj_passive|``. An axis shows the
    logarithm of the improvement ``|obj_passive| / |obj| = 1 / (1 - gain)``, divided by the
    largest ``|log|`` any run has on that axis: radius 0.5 is passive, 1 the best run's
    improvement and 0 the worst run's degradation of the same factor. Returns the radii
    and each axis's factor (>= 1; 1 where no run differs). NaN gains stay NaN.
    """
    ratio = 1.0 - np.asarray(gains, dtype=float)          # |obj| / |obj_passive|
    with np.errstate(divide='ignore', invalid='ignore'):
        level = -np.log10(np.where(ratio > 0, ratio, np.nan))
    largest = np.nanmax(np.abs(level), axis=0, initial=0.0)
    return 0.5 + 0.5 * level / np.where(largest > 0, largest, 1.0), 10.0 ** largest


#: How the spider charts are normalised, as their captions say it.
SPIDER_NORMALISATION = (
    'Each axis is normalised on its own: it shows log10(|obj_passive| / |obj|) divided by '
    'the largest magnitude any run has on that axis, so passive is the dashed middle ring, '
    'the outer ring the largest improvement and the centre the largest degradation by the '
    'factor printed under the axis name (x N). Outward is better; no axis collapses.')


def _spider_figure(path: Path, runs: Sequence[RunRecord], title: str,
                   colours: Mapping[str, str]) -> str:
    """Radar chart of the gains on :data:`SPIDER_AXES`, normalised by :func:`spider_radius`."""
    names = list(SPIDER_AXES)
    angles = np.linspace(0.0, 2 * math.pi, len(names), endpoint=False)
    closed = np.append(angles, angles[0])
    gains = np.array([[float(gains_of(run).get(name, math.nan)) for name in names]
                      for run in runs])
    radii, factors = spider_radius(gains)
    fig = Figure(figsize=(8.4, 6.4), layout='constrained')
    ax = fig.add_subplot(projection='polar')
    ax.set_theta_offset(math.pi / 2)
    ax.set_theta_direction(-1)
    for run, label, r in zip(runs, run_labels(runs), radii):
        colour = colours[run.controller]
        ax.plot(closed, np.append(r, r[0]), '-o', color=colour, lw=1.6, ms=3.5, label=label)
        ax.fill(closed, np.append(r, r[0]), color=colour, alpha=0.06)
    ring = np.linspace(0.0, 2 * math.pi, 361)
    ax.plot(ring, np.full_like(ring, 0.5), color='black', lw=1.4, ls='--', label='passive')
    ax.set_ylim(0.0, 1.0)
    ax.set_yticks([0.0, 0.25, 0.5, 0.75, 1.0])
    ax.set_yticklabels([])
    ax.set_xticks(angles)
    ax.set_xticklabels([f'{SPIDER_AXES[name]}\n(x {factor:.3g})'
                        for name, factor in zip(names, factors)], fontsize='small')
    ax.grid(True, alpha=0.5)
    handles, labels = ax.get_legend_handles_labels()
    fig.legend(handles, labels, loc='outside right center', fontsize='small')
    fig.suptitle(title)
    return save(fig, path)


# -- any runs (``suspension plot``) -------------------------------------------------------
def draw_run_figures(out: Path, runs: Sequence[RunRecord],
                     colours: Mapping[str, str]) -> list[str]:
    """
    Draw the figures of ``suspension plot`` for any runs (PSD over their scoring windows).

    ``plot_time.png``: body acceleration, deflection, dynamic tire load, actuator force and
    road; ``plot_psd.png``: the body acceleration's PSD; ``plot_gains.png``: the gains
    against passive of the runs that have them (skipped when none has). Returns the paths.
    """
    out.mkdir(parents=True, exist_ok=True)
    names = ', '.join(dict.fromkeys(run.scenario for run in runs))
    paths = [_time_figure(out / 'plot_time.png', runs, (_ACC, _DEFL, _FDYN, _FORCE, _ROAD),
                          f'{names}: time responses (scoring window shaded)', colours,
                          height=2.0),
             _psd_figure(out / 'plot_psd.png', runs, f'{names}: PSD of body acceleration',
                         colours)]
    with_gains = [run for run in runs if gains_of(run)]
    if with_gains:
        paths.append(_spider_figure(out / 'plot_gains.png', with_gains,
                                    f'Performance gains against passive\n{names}', colours))
    return paths


def _psd_figure(path: Path, runs: Sequence[RunRecord], title: str,
                colours: Mapping[str, str]) -> str:
    """Welch PSD of the body acceleration over each run's window, log-log."""
    fig = Figure(figsize=(9.0, 4.6), layout='constrained')
    ax = fig.subplots()
    for run, label in zip(runs, run_labels(runs)):
        if 'psd' in run.meta:       # a decimated run: its PSD computed as it was read
            if run.meta['psd'] is None:
                continue
            f, psd = run.meta['psd']
        else:
            mask = run.window_mask()
            try:
                f, psd = welch_psd(run['body_acceleration'][mask], sampling_rate(run.t[mask]))
            except ValueError:
                continue    # not uniformly sampled: the run keeps its time responses
        ax.loglog(f[1:], psd[1:], label=label, color=colours[run.controller],
                  lw=1.6 if run.controller == 'passive' else 1.2)
    ax.axvspan(4.0, 8.0, color='#f0e0c0', alpha=0.35, lw=0, label='4-8 Hz (ISO 2631)')
    ax.set_xlabel('frequency (Hz)')
    ax.set_ylabel('PSD of body acceleration ((m/s$^2$)$^2$/Hz)')
    ax.grid(True, which='both', alpha=0.3)
    fig.suptitle(title)
    top_legend(ax)
    return save(fig, path)
