"""
Spectral figures: the random road against ISO 8608 (Fig. 3), body-acceleration spectra.

- :func:`road_figure`: the random road's profile over distance and its spatial PSD
  against the ISO 8608 class band (paper Fig. 3);
- :func:`fft_figure`: the paper's FFT magnitude over 0-10 Hz (Figs. 9-10) beside the Welch
  PSD up to 25 Hz, where wheel hop (about 13 Hz) shows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

from matplotlib.figure import Figure
import numpy as np
from suspension_msgs_py.config import ConfigError
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.report.canvas import save, top_legend
from suspension_sim.evaluation.report.runs import run_labels
from suspension_sim.evaluation.scores import acceleration_spectrum, sampling_rate, welch_psd
from suspension_sim.roads import IsoRandomRoad
from suspension_sim.scenario import load_scenario

#: Upper ends of the FFT (as the paper) and of the Welch PSD (past wheel hop), Hz.
FFT_MAX = 10.0
PSD_MAX = 25.0
#: Welch segment of the acceleration PSD and of the road PSD, s.
PSD_SEGMENT = 2.0
#: An ISO 8608 class spans a factor of 2 either side of its geometric mean Gq(n0).
CLASS_HALF_WIDTH = 2.0

ROAD_CAPTION = (
    'Random road (paper Fig. 3): the profile the runs drove over, against distance, and its '
    'one-sided spatial PSD (Welch, 2 s segments) against the ISO 8608 class band (shaded: '
    "Gq(n0) from half to twice the class mean, (n0/n)^2 slope) and the model's own target.")
FFT_CAPTION = (
    'left, the FFT magnitude over 0-10 Hz as the paper draws it ({fig}); right, the Welch '
    'PSD of the same signal up to 25 Hz (log scale). Energy near the wheel-hop frequency '
    '(about 13 Hz) lies outside the 0-10 Hz window, so the left panel alone flatters a law '
    'that moves the body there; the right one shows it.')


def _window(run: RunRecord) -> tuple[np.ndarray, float] | None:
    """Body acceleration over the scoring window and its rate; None if not uniform."""
    mask = run.window_mask()
    try:
        return run['body_acceleration'][mask], sampling_rate(run.t[mask])
    except ValueError:
        return None


def fft_figure(path: Path, runs: Sequence[RunRecord], title: str,
               colours: Mapping[str, str]) -> str:
    """Draw the FFT 0-10 Hz and the Welch PSD 0-25 Hz of body acceleration, one line per run."""
    fig = Figure(figsize=(12.0, 4.8), layout='constrained')
    fft_ax, psd_ax = fig.subplots(1, 2)
    for run, label in zip(runs, run_labels(runs)):
        signal = _window(run)
        if signal is None:
            continue
        lw = 1.6 if run.controller == 'passive' else 1.1
        fft_ax.plot(*acceleration_spectrum(*signal, FFT_MAX), label=label,
                    color=colours[run.controller], lw=lw)
        f, psd = welch_psd(*signal, PSD_SEGMENT)
        keep = (f > 0) & (f <= PSD_MAX)
        psd_ax.semilogy(f[keep], psd[keep], color=colours[run.controller], lw=lw)
    # ISO 2631 (as the paper cites it): the 4-10 Hz band matters most for comfort.
    fft_ax.axvspan(4.0, FFT_MAX, color='#f0e0c0', alpha=0.35, lw=0, label='4-10 Hz')
    fft_ax.set_xlim(0.0, FFT_MAX)
    fft_ax.set_ylim(bottom=0.0)
    fft_ax.set_xlabel('frequency (Hz)')
    fft_ax.set_ylabel('FFT magnitude (m/s$^2$)')
    psd_ax.axvspan(FFT_MAX, PSD_MAX, color='#e0e0e0', alpha=0.5, lw=0)
    psd_ax.text(FFT_MAX + 0.3, 0.98, "outside the paper's window",
                transform=psd_ax.get_xaxis_transform(), va='top', fontsize='small')
    psd_ax.set_xlim(0.0, PSD_MAX)
    psd_ax.set_xlabel('frequency (Hz)')
    psd_ax.set_ylabel('Welch PSD ((m/s$^2$)$^2$/Hz)')
    for ax in (fft_ax, psd_ax):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    top_legend(fft_ax, 4)
    return save(fig, path)


def _iso_road(run: RunRecord) -> IsoRandomRoad | None:
    """Load the run's random road from its scenario file, None if it has none."""
    try:
        road = load_scenario(run.scenario).road
    except ConfigError:
        return None
    return road if isinstance(road, IsoRandomRoad) else None


def road_figure(path: Path, run: RunRecord) -> str:
    """Draw the road profile against distance and its spatial PSD against the ISO class band."""
    road = _iso_road(run)
    speed = road.speed if road is not None else 1.0
    fig = Figure(figsize=(10.0, 7.2), layout='constrained')
    profile_ax, psd_ax = fig.subplots(2, 1, height_ratios=(1.0, 1.4))
    distance = run.t * speed
    profile_ax.plot(distance, 1e3 * run['road_height'], color='#404040', lw=0.7)
    profile_ax.set_xlim(distance[0], distance[-1])
    profile_ax.set_xlabel('distance (m)' if road is not None else 'time (s)')
    profile_ax.set_ylabel('road height (mm)')
    profile_ax.grid(True, alpha=0.3)
    f, psd = welch_psd(run['road_height'], sampling_rate(run.t), PSD_SEGMENT)
    n, spatial = f / speed, psd * speed           # cycles/m, m^3 (m^2/Hz times m/s)
    keep = n > 0
    psd_ax.loglog(n[keep], spatial[keep], color='#404040', lw=1.0, label='measured (Welch)')
    if road is not None:
        grid = np.geomspace(max(n[keep][0], 1e-3), n[keep][-1], 200)
        slope = (road.n0 / grid) ** 2
        psd_ax.fill_between(grid, road.gq / CLASS_HALF_WIDTH * slope,
                            road.gq * CLASS_HALF_WIDTH * slope, color='#9ecae1', alpha=0.5,
                            lw=0, label='ISO 8608 class band')
        psd_ax.loglog(grid, road.gq * slope, color='#08519c', lw=1.2,
                      label=f'class mean Gq(n0) = {1e6 * road.gq:g}e-6 m$^3$')
        psd_ax.loglog(grid, road.target_psd(grid), '--', color='#d62728', lw=1.0,
                      label='model target (with the n00 roll-off)')
        psd_ax.set_xlabel('spatial frequency n (cycles/m)')
        psd_ax.set_ylabel('displacement PSD Gd(n) (m$^3$)')
    psd_ax.grid(True, which='both', alpha=0.3)
    psd_ax.legend(fontsize='small')
    fig.suptitle(f'{run.scenario}: road profile and its PSD (paper Fig. 3)')
    return save(fig, path)
