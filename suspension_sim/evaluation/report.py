"""Benchmark report: tables beside the paper's numbers and the paper's figures, as PNG.

:func:`write_report` takes :class:`ReportRun` records (however the runs were produced: in
process, from a bag, from a file) and writes ``report.md``, ``report.html`` and the figures
into a directory. Both documents are rendered from one list of blocks, so they carry the
same tables. Figures (Figs. 4-13 of the paper, and a sprung-mass study):

- ``fig_bump_time.png``, ``fig_bump_plus25_time.png``: body acceleration, suspension
  deflection and dynamic tire load on the bump (Figs. 4-6), the +25 % bump with its limits;
- ``fig_sine_time.png``, ``fig_random_time.png``: body acceleration (Figs. 7-8);
- ``fig_sine_fft.png``, ``fig_random_fft.png``: FFT magnitude 0-10 Hz (Figs. 9-10);
- ``fig_gains_<scenario>.png``: spider charts of the performance gains (Figs. 11-13);
- ``fig_mass_study.png``: runs at other than nominal sprung mass beside the nominal ones.

A figure whose runs are absent is skipped, and the report says so.
"""

from __future__ import annotations

from dataclasses import dataclass
import html
import math
from pathlib import Path
import re
from typing import Any, Iterable, Mapping, Sequence

import matplotlib

# Files only, no display: the report is written on headless machines (CI, a robot).
matplotlib.use('Agg')
from matplotlib.colors import to_hex, to_rgb  # noqa: E402  (after the backend is chosen)
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
import numpy as np  # noqa: E402

from suspension_sim.evaluation import paper  # noqa: E402
from suspension_sim.evaluation.scores import BASIC_SCORES, SCORES  # noqa: E402

#: Signals every :class:`ReportRun` must carry (SI units, sampled at ``t``).
REQUIRED_SIGNALS = ('body_acceleration', 'deflection', 'tire_load', 'sprung_mass')

#: Controllers in report order, their labels and colours (the same in every figure).
CONTROLLER_ORDER = ('passive', 'pid', 'tdc', 'nnc', 'tdannc', 'skyhook')
CONTROLLER_LABELS = {'passive': 'Passive', 'pid': 'PID', 'tdc': 'TDC', 'nnc': 'NNC',
                     'tdannc': 'TDANNC', 'skyhook': 'Skyhook'}
CONTROLLER_COLOURS = {'passive': '#404040', 'pid': '#ff7f0e', 'tdc': '#1f77b4',
                      'nnc': '#2ca02c', 'tdannc': '#d62728', 'skyhook': '#9467bd'}
#: Colours for controllers not in :data:`CONTROLLER_COLOURS`, in order of appearance.
EXTRA_COLOURS = ('#8c564b', '#e377c2', '#17becf', '#bcbd22', '#7f7f7f')

#: The paper's roads in report order, with section titles.
SCENARIO_ORDER = ('bump', 'bump_plus25', 'sine', 'random_d')
SCENARIO_TITLES = {'bump': 'Bump road (eq. 42)',
                   'bump_plus25': 'Bump road +25 % (section 4.4)',
                   'sine': 'Sine road (eq. 43)',
                   'random_d': 'Random road, ISO 8608 class D (eq. 44)'}
#: The paper's figure numbers of each spider chart.
GAIN_FIGURES = {'bump': 'Fig. 11', 'sine': 'Fig. 12', 'random_d': 'Fig. 13'}

#: The mass label of runs at nominal sprung mass; runs with any other label form the study.
NOMINAL = 'nominal'
MASS_ORDER = ('nominal', 'heavy', 'ramp')
MASS_STYLES = {'nominal': '-', 'heavy': '--', 'ramp': '-.'}

#: The spider-chart axes (gain names) and their labels; ``acc_min`` gains compare magnitudes.
SPIDER_AXES = {'acc_max': 'max acc', 'acc_rms': 'rms acc', 'acc_min': '|min acc|',
               'defl_max': 'max defl', 'defl_std': 'std defl', 'fdyn_max': 'max F_dyn',
               'fdyn_rms': 'rms F_dyn'}
#: Gains below this are drawn on it (marked): one run far worse than passive would
#: otherwise squeeze every other polygon into the centre.
GAIN_FLOOR = -1.0

#: Scores of the per-road tables, in order (the constraint checks have their own table).
TABLE_SCORES = BASIC_SCORES + ('acc_wk_rms',)
#: Keys of :func:`~suspension_sim.evaluation.scores.full_scores` that are not objectives.
CHECK_KEYS = tuple(name for name in SCORES if name not in TABLE_SCORES)

#: Decimal places per unit in the tables.
DECIMALS = {'m/s^2': 3, 'm': 5, 'N': 1}

DPI = 110
#: Time span of the bump figures (s), as the paper's Figs. 4-6.
BUMP_SPAN = (0.0, 1.5)
#: Detail span of the sine and random time figures (s): 10 s of 13 Hz wheel hop is a blur.
DETAIL_SPAN = (2.0, 4.0)
FFT_MAX = 10.0

DEFAULT_TITLE = 'Active suspension benchmark: results beside the paper'


@dataclass(eq=False)
class ReportRun:
    """One run as the report sees it, whatever produced it (SI units).

    Compared by identity: its arrays make value equality ambiguous.
    """

    scenario: str
    controller: str
    mass: str
    t: np.ndarray
    signals: dict[str, np.ndarray]
    scores: dict[str, float]
    gains: dict[str, float] | None
    spectrum: tuple[np.ndarray, np.ndarray]
    bag: str | None = None

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float)
        self.signals = {name: np.asarray(x, dtype=float) for name, x in self.signals.items()}
        missing = [name for name in REQUIRED_SIGNALS if name not in self.signals]
        if missing:
            raise ValueError(f'{self.name}: signals lack {", ".join(missing)}')
        wrong = [name for name, x in self.signals.items() if x.shape != self.t.shape]
        if self.t.ndim != 1 or wrong:
            raise ValueError(f'{self.name}: t and signals {", ".join(wrong)} differ in shape')
        # A run without a spectrum (e.g. too short) still gets its tables and time figures.
        f, magnitude = self.spectrum if self.spectrum is not None else ((), ())
        self.spectrum = (np.asarray(f, dtype=float), np.asarray(magnitude, dtype=float))

    @property
    def name(self) -> str:
        """``scenario/controller/mass``, for messages."""
        return f'{self.scenario}/{self.controller}/{self.mass}'


# -- formatting --------------------------------------------------------------------------


def format_score(name: str, value: Any) -> str:
    """A score as the tables print it: decimals by its unit in SCORES, checks as ok/VIOLATED."""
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
    """A fraction (0.123) as a percentage (+12.3 %); n/a when missing or not finite."""
    if fraction is None or not math.isfinite(float(fraction)):
        return 'n/a'
    return f'{100 * float(fraction):{"+" if sign else ""}.1f} %'


def controller_label(controller: str) -> str:
    """Display name of a controller (PID, TDANNC, ...)."""
    return CONTROLLER_LABELS.get(controller, controller)


def controller_colours(controllers: Iterable[str]) -> dict[str, str]:
    """A colour per controller: fixed for the known ones, the others in order of appearance."""
    colours = dict(CONTROLLER_COLOURS)
    extra = iter(EXTRA_COLOURS * 4)
    for name in controllers:
        if name not in colours:
            colours[name] = next(extra, '#000000')
    return colours


def _sorted_runs(runs: Iterable[ReportRun]) -> list[ReportRun]:
    """Runs in controller order, then mass order; unknown names after, as given."""
    runs = list(runs)
    index = {id(run): i for i, run in enumerate(runs)}

    def key(run):
        c = (CONTROLLER_ORDER.index(run.controller) if run.controller in CONTROLLER_ORDER
             else len(CONTROLLER_ORDER))
        m = MASS_ORDER.index(run.mass) if run.mass in MASS_ORDER else len(MASS_ORDER)
        return c, m, index[id(run)]
    return sorted(runs, key=key)


def _scenarios(runs: Iterable[ReportRun]) -> list[str]:
    """Scenario labels: the paper's roads in order, then the others as they first appear."""
    seen = []
    for run in runs:
        if run.scenario not in seen:
            seen.append(run.scenario)
    return ([s for s in SCENARIO_ORDER if s in seen]
            + [s for s in seen if s not in SCENARIO_ORDER])


def _labels(runs: Sequence[ReportRun], with_mass: bool = False) -> list[str]:
    """Legend labels; a repeated label gets a number so two runs never look like one."""
    labels, counts = [], {}
    for run in runs:
        label = controller_label(run.controller)
        if with_mass:
            label = f'{label}, {run.mass}'
        counts[label] = counts.get(label, 0) + 1
        labels.append(label if counts[label] == 1 else f'{label} ({counts[label]})')
    return labels


def _safe(name: str) -> str:
    """A scenario label as a file-name part."""
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', name)


# -- the document model: one list of blocks, rendered as Markdown and as HTML ------------


class _Document:
    """Headings, paragraphs, lists, tables and images, rendered two ways."""

    def __init__(self):
        self.blocks: list[tuple] = []

    def heading(self, level: int, text: str):
        self.blocks.append(('heading', level, text))

    def para(self, text: str):
        self.blocks.append(('para', text))

    def bullets(self, items: Iterable[str]):
        items = list(items)
        if items:
            self.blocks.append(('bullets', items))

    def table(self, headers: Sequence[str], rows: Sequence[Sequence[str]],
              align: str | None = None):
        """``align``: one character per column, ``l`` or ``r`` (default: first l, rest r)."""
        align = align or 'l' + 'r' * (len(headers) - 1)
        self.blocks.append(('table', list(headers), [list(r) for r in rows], align))

    def image(self, filename: str, caption: str):
        self.blocks.append(('image', filename, caption))

    def markdown(self) -> str:
        out = []
        for block in self.blocks:
            kind = block[0]
            if kind == 'heading':
                out.append('#' * block[1] + ' ' + block[2])
            elif kind == 'para':
                out.append(block[1])
            elif kind == 'bullets':
                out.append('\n'.join(f'- {item}' for item in block[1]))
            elif kind == 'table':
                _, headers, rows, align = block
                cell = lambda text: (  # noqa: E731
                    str(text).replace('|', '\\|').replace('\n', ' '))
                lines = ['| ' + ' | '.join(cell(h) for h in headers) + ' |',
                         '|' + '|'.join('---:' if a == 'r' else '---' for a in align) + '|']
                lines += ['| ' + ' | '.join(cell(c) for c in row) + ' |' for row in rows]
                out.append('\n'.join(lines))
            elif kind == 'image':
                _, filename, caption = block
                out.append(f'![{caption}]({filename})\n\n*{caption}*')
        return '\n\n'.join(out) + '\n'

    @staticmethod
    def _inline(text: str) -> str:
        # Backticks mark code in both renderings; everything else is plain text.
        return re.sub(r'`([^`]+)`', r'<code>\1</code>', html.escape(str(text)))

    def html(self, title: str) -> str:
        body = []
        for block in self.blocks:
            kind = block[0]
            if kind == 'heading':
                level, text = block[1], block[2]
                anchor = re.sub(r'[^a-z0-9]+', '-', text.lower()).strip('-')
                body.append(f'<h{level} id="{anchor}">{self._inline(text)}</h{level}>')
            elif kind == 'para':
                body.append(f'<p>{self._inline(block[1])}</p>')
            elif kind == 'bullets':
                items = ''.join(f'<li>{self._inline(item)}</li>' for item in block[1])
                body.append(f'<ul>{items}</ul>')
            elif kind == 'table':
                _, headers, rows, align = block
                style = ['left' if a == 'l' else 'right' for a in align]
                head = ''.join(f'<th style="text-align:{s}">{self._inline(h)}</th>'
                               for h, s in zip(headers, style))
                lines = [''.join(f'<td style="text-align:{s}"'
                                 + (' class="bad"' if 'VIOLATED' in str(c) else '')
                                 + f'>{self._inline(c)}</td>' for c, s in zip(row, style))
                         for row in rows]
                rows_html = ''.join(f'<tr>{line}</tr>' for line in lines)
                body.append(f'<table><thead><tr>{head}</tr></thead>'
                            f'<tbody>{rows_html}</tbody></table>')
            elif kind == 'image':
                _, filename, caption = block
                src = html.escape(filename, quote=True)
                body.append(f'<figure><img src="{src}" alt="{html.escape(caption, quote=True)}">'
                            f'<figcaption>{self._inline(caption)}</figcaption></figure>')
        return ('<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
                f'<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n'
                '<body>\n' + '\n'.join(body) + '\n</body>\n</html>\n')


_CSS = ('body{font-family:sans-serif;max-width:75em;margin:1em auto;padding:0 1em;'
        'line-height:1.4;color:#222}'
        'table{border-collapse:collapse;margin:0.5em 0 1em;font-size:0.9em}'
        'th,td{border:1px solid #bbb;padding:0.2em 0.5em}th{background:#eee}'
        'tbody tr:nth-child(even){background:#f7f7f7}td.bad{color:#b00;font-weight:bold}'
        'figure{margin:1em 0}img{max-width:100%;border:1px solid #ddd}'
        'figcaption{font-style:italic;font-size:0.9em}code{background:#f2f2f2;padding:0 0.2em}')


# -- figures -----------------------------------------------------------------------------


def _span_mask(t: np.ndarray, span: tuple[float, float] | None) -> np.ndarray:
    if span is None:
        return np.ones(t.shape, dtype=bool)
    return (t >= span[0] - 1e-9) & (t <= span[1] + 1e-9)


def _save(fig: Figure, path: Path) -> str:
    fig.savefig(path, dpi=DPI)
    return str(path)


#: Time-figure panels: signal, axis label, scale from SI to the plotted unit, relative
#: height (the sprung mass needs less room than a response).
_ACC = ('body_acceleration', 'body acceleration (m/s$^2$)', 1.0, 1.0)
_DEFL = ('deflection', 'suspension deflection (mm)', 1e3, 1.0)
_FDYN = ('tire_load', 'dynamic tire load (N)', 1.0, 1.0)
_MASS = ('sprung_mass', 'sprung mass (kg)', 1.0, 0.5)


def _top_legend(ax, columns: int = 7):
    """One legend just above the top panel, where it never hides a line."""
    handles, labels = ax.get_legend_handles_labels()
    ax.legend(handles, labels, loc='lower center', bbox_to_anchor=(0.5, 1.0),
              ncol=min(columns, len(labels)), fontsize='small', frameon=False)


def _shade(colour: str, mass: str) -> str:
    """The controller's colour, darker for the heavy and lighter for other masses."""
    rgb = np.array(to_rgb(colour))
    if mass == NOMINAL:
        return to_hex(rgb)
    if mass == 'heavy':
        return to_hex(rgb * 0.55)
    return to_hex(rgb + (1.0 - rgb) * 0.4)


def _limit(runs: Sequence[ReportRun], name: str) -> float | None:
    """A limit every run's scores agree on (travel limit, static wheel load), else None."""
    values = {float(run.scores[name]) for run in runs
              if name in run.scores and math.isfinite(float(run.scores[name]))}
    return values.pop() if len(values) == 1 else None


def _time_figure(path: Path, runs: Sequence[ReportRun], panels, span, title: str,
                 colours: Mapping[str, str],
                 limits: Mapping[str, tuple[float, str]] | None = None,
                 height: float = 2.6) -> str:
    """Stacked panels sharing the time axis, one line per run.

    ``limits`` maps a signal to (value in SI, label): drawn dashed at +/- value.
    """
    ratios = [panel[3] for panel in panels]
    fig = Figure(figsize=(9.0, 1.2 + height * sum(ratios)), layout='constrained')
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False,
                        height_ratios=ratios)[:, 0]
    labels = _labels(runs)
    for ax, (signal, ylabel, scale, _) in zip(axes, panels):
        for run, label in zip(runs, labels):
            mask = _span_mask(run.t, span)
            ax.plot(run.t[mask], run.signals[signal][mask] * scale, label=label,
                    color=colours[run.controller],
                    lw=1.6 if run.controller == 'passive' else 1.2)
        limit = (limits or {}).get(signal)
        if limit is not None:
            value, text = limit
            for sign in (1, -1):
                ax.axhline(sign * value * scale, color='black', ls='--', lw=1.0)
            ax.text(0.99, value * scale, f'+/- {text}', transform=ax.get_yaxis_transform(),
                    ha='right', va='bottom', fontsize='small')
            ax.margins(y=0.08)
        if signal != 'sprung_mass':
            ax.axhline(0.0, color='#999999', lw=0.6, zorder=0)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel('time (s)')
    if span is not None:
        axes[-1].set_xlim(*span)
    fig.suptitle(title)
    _top_legend(axes[0])
    return _save(fig, path)


def _mass_figure(path: Path, runs: Sequence[ReportRun], span, title: str,
                 colours: Mapping[str, str]) -> str:
    """One column per controller; rows acceleration, deflection, sprung mass; a line per mass."""
    controllers = list(dict.fromkeys(run.controller for run in runs))
    panels = (_ACC, _DEFL, _MASS)
    fig = Figure(figsize=(4.6 * len(controllers) + 0.8, 7.4), layout='constrained')
    axes = fig.subplots(len(panels), len(controllers), sharex=True, sharey='row',
                        squeeze=False, height_ratios=[panel[3] for panel in panels])
    for column, controller in enumerate(controllers):
        mine = [run for run in runs if run.controller == controller]
        for row, (signal, ylabel, scale, _) in enumerate(panels):
            ax = axes[row, column]
            for run, label in zip(mine, _labels(mine, with_mass=True)):
                mask = _span_mask(run.t, span)
                ax.plot(run.t[mask], run.signals[signal][mask] * scale,
                        MASS_STYLES.get(run.mass, ':'), label=label,
                        color=_shade(colours[controller], run.mass),
                        lw=1.5 if run.mass == NOMINAL else 1.1)
            if signal != 'sprung_mass':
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


def _road_time_figure(path: Path, runs: Sequence[ReportRun], title: str,
                      colours: Mapping[str, str]) -> str:
    """Body acceleration over the whole run and over a detail span below it."""
    end = max(float(run.t[-1]) for run in runs)
    spans = [(None, 'time (s): whole run')]
    if end > DETAIL_SPAN[1]:
        spans.append((DETAIL_SPAN, f'time (s): detail {DETAIL_SPAN[0]:g}-{DETAIL_SPAN[1]:g} s'))
    fig = Figure(figsize=(9.0, 1.2 + 2.6 * len(spans)), layout='constrained')
    axes = fig.subplots(len(spans), 1, squeeze=False)[:, 0]
    labels = _labels(runs)
    for ax, (span, xlabel) in zip(axes, spans):
        for run, label in zip(runs, labels):
            mask = _span_mask(run.t, span)
            ax.plot(run.t[mask], run.signals['body_acceleration'][mask], label=label,
                    color=colours[run.controller], lw=0.8 if span is None else 1.3)
        ax.set_xlim(*(span or (0.0, end)))
        ax.set_ylabel('body acceleration (m/s$^2$)')
        ax.set_xlabel(xlabel)
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    _top_legend(axes[0])
    return _save(fig, path)


def _fft_figure(path: Path, runs: Sequence[ReportRun], title: str,
                colours: Mapping[str, str]) -> str:
    """FFT magnitude of the body acceleration, 0-10 Hz, one line per run."""
    fig = Figure(figsize=(9.0, 4.6), layout='constrained')
    ax = fig.subplots()
    for run, label in zip(runs, _labels(runs)):
        f, magnitude = run.spectrum
        keep = f <= FFT_MAX * (1 + 1e-12)
        ax.plot(f[keep], magnitude[keep], label=label, color=colours[run.controller],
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


def _spider_figure(path: Path, runs: Sequence[ReportRun], title: str,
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
    for run, label in zip(runs, _labels(runs)):
        gains = np.array([float(run.gains.get(name, math.nan)) for name in names])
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


# -- the report --------------------------------------------------------------------------


def _meta_rows(meta: Mapping[str, Any]) -> list[list[str]]:
    known = ('date', 'machine', 'command', 'wall_time', 'git_revision')
    keys = [k for k in known if k in meta] + [k for k in meta if k not in known]
    rows = []
    for key in keys:
        value = meta[key]
        if key == 'wall_time' and isinstance(value, (int, float)):
            value = f'{value:.1f} s'
        rows.append([key.replace('_', ' '), f'`{value}`' if key == 'command' else str(value)])
    return rows


def _score_table(doc: _Document, runs: Sequence[ReportRun]):
    extras = []
    for run in runs:
        extras += [k for k in run.scores
                   if k not in SCORES and k not in extras and not isinstance(run.scores[k], str)]
    names = list(TABLE_SCORES) + extras
    headers = ['controller'] + [
        f'{n} ({SCORES[n][0]})' if n in SCORES else n for n in names]
    rows = [[label] + [format_score(n, run.scores.get(n)) for n in names]
            for run, label in zip(runs, _labels(runs))]
    doc.table(headers, rows)


def _gain_table(doc: _Document, runs: Sequence[ReportRun]):
    with_gains = [(run, label) for run, label in zip(runs, _labels(runs)) if run.gains]
    if not with_gains:
        doc.para('No performance gains (no controlled run beside a passive one).')
        return
    names = list(BASIC_SCORES) + [n for n in ('acc_wk_rms',)
                                  if any(n in run.gains for run, _ in with_gains)]
    doc.para('Performance gains `P_g = 1 - |obj| / |obj_passive|` (eq. 11) against the passive '
             'run on the same road: positive is better than passive.')
    rows = [[label] + [format_percent(run.gains.get(n)) for n in names]
            for run, label in with_gains]
    doc.table(['controller'] + names, rows)


def _check_cell(ok: Any, margin: Any, margin_name: str) -> str:
    """``ok`` or ``VIOLATED`` with the margin (limit - value) and its unit."""
    if ok is None:
        return 'n/a'
    verdict = 'ok' if ok else 'VIOLATED'
    return f'{verdict} (margin {format_with_unit(margin_name, margin)})'


def _constraint_table(doc: _Document, runs: Sequence[ReportRun]):
    travel = _limit(runs, 'travel_limit')
    static = _limit(runs, 'static_wheel_load')
    doc.para('Constraints: travel `max |x_c - x_w| <= '
             + (format_with_unit('travel_limit', travel) if travel is not None else 'limit')
             + '` (eq. 10); tire load `rms F_dyn < (m_c + m_w) g = '
             + (format_with_unit('static_wheel_load', static) if static is not None
                else 'static wheel load')
             + '` (eq. 9), and the same on `max |F_dyn|` (the tire never leaves the road). '
             'The margin is limit - value: negative when violated.')
    rows = []
    for run, label in zip(runs, _labels(runs)):
        s = run.scores
        rows.append([label,
                     _check_cell(s.get('travel_ok'), s.get('travel_margin'), 'travel_margin'),
                     _check_cell(s.get('tire_load_ok'), s.get('tire_load_margin'),
                                 'tire_load_margin'),
                     _check_cell(s.get('tire_load_peak_ok'), s.get('tire_load_peak_margin'),
                                 'tire_load_peak_margin')])
    doc.table(['controller', 'travel (eq. 10)', 'tire load, rms (eq. 9)', 'tire load, peak'],
              rows, 'lrrr')


def _difference(measured: Any, published: float, name: str) -> str:
    if measured is None or not math.isfinite(float(measured)):
        return 'n/a'
    delta = float(measured) - published
    text = format_score(name, delta)
    text = text if text.startswith('-') else '+' + text
    return f'{text} ({format_percent(delta / published) if published else "n/a"})'


def _paper_bump_table(doc: _Document, runs: Sequence[ReportRun]):
    columns = list(paper.BUMP_COLUMNS)
    doc.para(f"Beside the paper's numbers ({paper.SOURCE}). Difference = measured - paper "
             "(in % of the paper). The paper's peak is read as `acc_max`, its largest "
             'positive value (the largest magnitude is in the `acc_min` column above).')
    headers = ['controller']
    for name in columns:
        unit = SCORES[name][0]
        headers += [f'{name} ({unit})', 'paper', 'difference']
    rows = []
    for run, label in zip(runs, _labels(runs)):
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


def _reduction(runs: Sequence[ReportRun], against: str) -> float | None:
    """Measured ``1 - rms_tdannc / rms_against`` of body acceleration, None if a run is absent."""
    by = {run.controller: run for run in runs}
    if 'tdannc' not in by or against not in by:
        return None
    mine, other = by['tdannc'].scores.get('acc_rms'), by[against].scores.get('acc_rms')
    if mine is None or other is None or not float(other):
        return None
    return 1.0 - float(mine) / float(other)


def _reduction_table(doc: _Document, scenario: str, runs: Sequence[ReportRun]):
    published = paper.tdannc_reduction(scenario)
    if published is None:
        return
    doc.para('Reduction of the rms body acceleration by TDANNC, `1 - rms_TDANNC / rms_other`, '
             'as the paper states it:')
    rows = [[controller_label(other), format_percent(_reduction(runs, other), sign=False),
             f'{value:.2f} %'] for other, value in published.items()]
    doc.table(['against', 'measured', 'paper'], rows)


def _plus25_verdict(doc: _Document, runs: Sequence[ReportRun]):
    doc.para(f'Paper (section 4.4): "{paper.PLUS25_CLAIM}"')
    rows = []
    for run, label in zip(runs, _labels(runs)):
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
        rows.append([label,
                     _check_cell(s.get('travel_ok'), s.get('travel_margin'), 'travel_margin'),
                     _check_cell(s.get('tire_load_ok'), s.get('tire_load_margin'),
                                 'tire_load_margin'),
                     measured, said, agree])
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


def _nominal_of(run: ReportRun, nominal: Sequence[ReportRun]) -> ReportRun | None:
    """The nominal-mass run of the same controller on the same road (label, else 'bump')."""
    for scenario in (run.scenario, 'bump'):
        for other in nominal:
            if other.controller == run.controller and other.scenario == scenario:
                return other
    return None


def _ratio(run: ReportRun, base: ReportRun, name: str) -> float:
    """``run / base`` of a score, NaN when either is missing or the base is zero."""
    a, b = run.scores.get(name), base.scores.get(name)
    if a is None or b is None or not float(b):
        return math.nan
    return float(a) / float(b)


def _with_nominal(study: Sequence[ReportRun], nominal: Sequence[ReportRun]) -> list[ReportRun]:
    """The study's runs and the nominal run of each of their controllers, in report order."""
    runs = []
    for run in study:
        base = _nominal_of(run, nominal)
        if base is not None and all(base is not r for r in runs):
            runs.append(base)
        runs.append(run)
    return _sorted_runs(runs)


def _mass_table(doc: _Document, study: Sequence[ReportRun], nominal: Sequence[ReportRun]):
    names = ('acc_max', 'acc_min', 'acc_rms', 'defl_max', 'fdyn_max')
    headers = (['scenario', 'controller', 'mass', 'm_c (kg)']
               + [f'{n} ({SCORES[n][0]})' for n in names]
               + ['acc_rms vs nominal', 'travel', 'tire load, rms', 'tire load, peak'])
    rows = []
    for run in _with_nominal(study, nominal):
        m = run.signals['sprung_mass']
        span = (f'{m.min():.2f}' if np.ptp(m) < 1e-9 else f'{m.min():.2f}-{m.max():.2f}')
        change = ''
        if run.mass != NOMINAL:
            base = _nominal_of(run, nominal)
            change = ('no nominal run' if base is None
                      else format_percent(_ratio(run, base, 'acc_rms') - 1.0))
        s = run.scores
        rows.append([run.scenario, controller_label(run.controller), run.mass, span]
                    + [format_score(n, s.get(n)) for n in names]
                    + [change, format_score('travel_ok', s.get('travel_ok')),
                       format_score('tire_load_ok', s.get('tire_load_ok')),
                       format_score('tire_load_peak_ok', s.get('tire_load_peak_ok'))])
    doc.table(headers, rows, 'lllr' + 'r' * len(names) + 'rrrr')


def write_report(out_dir, runs: Sequence[ReportRun], title: str = DEFAULT_TITLE,
                 notes: Sequence[str] = (), meta: Mapping[str, Any] | None = None) -> dict:
    """Write ``report.md``, ``report.html`` and the figures into ``out_dir``.

    Parameters
    ----------
    out_dir : path
        Created if absent; files of the same names are replaced.
    runs : sequence of ReportRun
        Runs at mass ``'nominal'`` fill the per-road tables and figures; the others form
        the mass study.
    title : str
        The report's title.
    notes : sequence of str
        Free text at the end (e.g. why results differ from the paper).
    meta : mapping, optional
        ``date``, ``machine``, ``command``, ``wall_time`` (s), ``git_revision`` and any
        other key, shown in a table under the title.

    Returns
    -------
    dict
        ``out_dir``, ``markdown`` and ``html`` (paths), ``figures`` (paths of the PNGs
        written) and ``skipped`` (file name -> reason).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    meta = dict(meta or {})
    runs = list(runs)
    colours = controller_colours(run.controller for run in _sorted_runs(runs))
    nominal = _sorted_runs(run for run in runs if run.mass == NOMINAL)
    study = _sorted_runs(run for run in runs if run.mass != NOMINAL)
    by_road = {s: [run for run in nominal if run.scenario == s] for s in _scenarios(nominal)}
    figures: list[str] = []
    skipped: dict[str, str] = {}
    placed: dict[str, list[tuple[str, str]]] = {}

    def figure(filename: str, scenario: str | None, caption: str, draw) -> None:
        """Draw one figure if its runs are present; remember where the report shows it."""
        present = by_road.get(scenario) if scenario is not None else study
        if not present:
            skipped[filename] = (f'no runs on {scenario!r}' if scenario is not None
                                 else 'no runs at other than nominal mass')
            return
        figures.append(draw(out / filename, present))
        placed.setdefault(scenario or '', []).append((filename, caption))

    limits = {}
    figure('fig_bump_time.png', 'bump',
           'Bump road: body acceleration, suspension deflection and dynamic tire load '
           '(paper Figs. 4-6).',
           lambda p, r: _time_figure(p, r, (_ACC, _DEFL, _FDYN), BUMP_SPAN,
                                     'Bump road (paper Figs. 4-6)', colours))
    plus25 = by_road.get('bump_plus25') or []
    travel, static = _limit(plus25, 'travel_limit'), _limit(plus25, 'static_wheel_load')
    if travel is not None:
        limits['deflection'] = (travel, f'travel limit {1e3 * travel:g} mm')
    if static is not None:
        limits['tire_load'] = (static, f'static wheel load {static:.0f} N')
    figure('fig_bump_plus25_time.png', 'bump_plus25',
           'Bump road +25 %: the same signals, with the travel limit and the static wheel '
           'load (dashed).',
           lambda p, r: _time_figure(p, r, (_ACC, _DEFL, _FDYN), BUMP_SPAN,
                                     'Bump road +25 % (paper section 4.4)', colours, limits))
    figure('fig_sine_time.png', 'sine', 'Sine road: body acceleration (paper Fig. 7).',
           lambda p, r: _road_time_figure(p, r, 'Sine road (paper Fig. 7)', colours))
    figure('fig_random_time.png', 'random_d',
           'Random road (class D): body acceleration (paper Fig. 8).',
           lambda p, r: _road_time_figure(p, r, 'Random road, class D (paper Fig. 8)',
                                          colours))
    figure('fig_sine_fft.png', 'sine',
           'Sine road: FFT magnitude of the body acceleration, 0-10 Hz (paper Fig. 9).',
           lambda p, r: _fft_figure(p, r, 'Sine road: FFT of body acceleration (paper Fig. 9)',
                                    colours))
    figure('fig_random_fft.png', 'random_d',
           'Random road: FFT magnitude of the body acceleration, 0-10 Hz (paper Fig. 10).',
           lambda p, r: _fft_figure(p, r,
                                    'Random road: FFT of body acceleration (paper Fig. 10)',
                                    colours))
    for scenario in list(SCENARIO_ORDER) + [s for s in by_road if s not in SCENARIO_ORDER]:
        filename = f'fig_gains_{_safe(scenario)}.png'
        with_gains = [run for run in by_road.get(scenario, []) if run.gains]
        if scenario in by_road and not with_gains:
            skipped[filename] = f'no performance gains on {scenario!r}'
            continue
        where = f' (paper {GAIN_FIGURES[scenario]})' if scenario in GAIN_FIGURES else ''
        name = SCENARIO_TITLES.get(scenario, scenario)
        figure(filename, scenario,
               f'{name}: performance gains against passive{where}; '
               f'gains below {100 * GAIN_FLOOR:.0f} % are drawn at the centre (x); a missing '
               'gain leaves a gap.',
               lambda p, r, name=name, where=where: _spider_figure(
                   p, [run for run in r if run.gains],
                   f'Performance gains against passive{where}\n{name}', colours))
    bumpy = any('bump' in run.scenario for run in _with_nominal(study, nominal))
    figure('fig_mass_study.png', None,
           'Sprung-mass study: body acceleration, suspension deflection and sprung mass, '
           'one column per controller (line style and shade: mass).',
           lambda p, r: _mass_figure(p, _with_nominal(r, nominal),
                                     BUMP_SPAN if bumpy else None,
                                     'Sprung-mass uncertainty (line style and shade: mass)',
                                     colours))

    doc = _document(title, meta, runs, nominal, study, by_road, placed, skipped, notes)
    md_path, html_path = out / 'report.md', out / 'report.html'
    md_path.write_text(doc.markdown(), encoding='utf-8')
    html_path.write_text(doc.html(title), encoding='utf-8')
    return {'out_dir': str(out), 'markdown': str(md_path), 'html': str(html_path),
            'figures': figures, 'skipped': skipped}


def _document(title, meta, runs, nominal, study, by_road, placed, skipped, notes) -> _Document:
    """The report's blocks, in reading order."""
    doc = _Document()
    doc.heading(1, title)
    if meta:
        doc.table(['', 'value'], _meta_rows(meta), 'll')
    doc.para(f'{len(runs)} runs: roads {", ".join(by_road) or "none"}; controllers '
             + ', '.join(controller_label(c) for c in dict.fromkeys(
                 run.controller for run in _sorted_runs(runs)))
             + (f'; {len(study)} runs at other than nominal sprung mass.' if study else '.'))
    doc.heading(2, 'Runs')
    doc.table(['scenario', 'controller', 'mass', 'samples', 'duration (s)', 'bag'],
              [[run.scenario, controller_label(run.controller), run.mass, str(run.t.size),
                f'{run.t[-1] - run.t[0]:.3f}' if run.t.size else 'n/a',
                f'`{run.bag}`' if run.bag else '-'] for run in runs], 'lllrrl')
    doc.para("Scores (`full_scores`, over each scenario's scoring window):")
    doc.table(['score', 'unit', 'meaning'],
              [[f'`{n}`', unit, text] for n, (unit, text) in SCORES.items()], 'lll')

    for scenario, road_runs in by_road.items():
        doc.heading(2, SCENARIO_TITLES.get(scenario, scenario))
        if scenario in paper.CLAIMS:
            doc.para(f'Paper: {paper.CLAIMS[scenario]}')
        _score_table(doc, road_runs)
        if scenario == 'bump':
            _paper_bump_table(doc, road_runs)
        _reduction_table(doc, scenario, road_runs)
        if scenario == 'random_d':
            doc.para(f'Paper (section 4.3): "{paper.RANDOM_LIMITS_CLAIM}"')
        _gain_table(doc, road_runs)
        if scenario == 'bump_plus25':
            doc.heading(3, "Verdict against the paper's +25 % claim")
            _plus25_verdict(doc, road_runs)
        doc.heading(3, 'Constraints')
        _constraint_table(doc, road_runs)
        for filename, caption in placed.get(scenario, []):
            doc.image(filename, caption)

    doc.heading(2, 'Sprung-mass study')
    if study:
        doc.para('Runs at other than nominal sprung mass, beside the nominal run of the same '
                 'controller on the same road.')
        _mass_table(doc, study, nominal)
        for filename, caption in placed.get('', []):
            doc.image(filename, caption)
    else:
        doc.para('No runs at other than nominal sprung mass: skipped.')

    doc.heading(2, 'Figures')
    written = [name for entries in placed.values() for name, _ in entries]
    doc.para(f'{len(written)} figures written: ' + (', '.join(f'`{n}`' for n in written)
                                                    or 'none') + '.')
    if skipped:
        doc.para('Skipped (their runs are absent):')
        doc.bullets(f'`{name}`: skipped, {reason}' for name, reason in skipped.items())
    absent = [s for s in SCENARIO_ORDER if s not in by_road]
    if absent:
        doc.para('Roads without runs (tables skipped): '
                 + ', '.join(f'`{s}`' for s in absent) + '.')
    if notes:
        doc.heading(2, 'Notes')
        doc.bullets(notes)
    return doc
