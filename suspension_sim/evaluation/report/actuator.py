"""
The actuator figure: force and power against time, the scoring window and saturation marked.

Power is the mechanical power the actuator exchanges with the suspension,
``|F (x_c' - x_w')|``, as :func:`~suspension_sim.evaluation.scores.actuator_scores` scores it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

from matplotlib.figure import Figure
import numpy as np
from suspension_msgs_py.config import ConfigError
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.report.canvas import limit_lines, save, shade_window, top_legend
from suspension_sim.evaluation.report.runs import run_labels
from suspension_sim.evaluation.scores import SATURATION_RTOL
from suspension_sim.params import load_plant

CAPTION = (
    "actuator force (after saturation) and power |F (x_c' - x_w')| of the controlled runs "
    'over the whole run; shaded: the scoring window; dashed: the actuator limit; dots: '
    'samples in saturation.')


def _force_limit() -> float | None:
    try:
        return load_plant().actuator_force_limit
    except ConfigError:
        return None


def actuator_figure(path: Path, runs: Sequence[RunRecord],
                    colours: Mapping[str, str]) -> str:
    """Force and power of every run that applies a force (passive's zero line is left out)."""
    limit = _force_limit()
    active = [run for run in runs if np.any(run['applied_force'] != 0.0)] or list(runs)
    fig = Figure(figsize=(10.0, 6.6), layout='constrained')
    force_ax, power_ax = fig.subplots(2, 1, sharex=True)
    for i, ax in enumerate((force_ax, power_ax)):
        shade_window(ax, active[0], label=i == 0)
    for run, label in zip(active, run_labels(active)):
        force = run['applied_force']
        power = np.abs(force * (run['body_velocity'] - run['wheel_velocity']))
        colour = colours[run.controller]
        force_ax.plot(run.t, force, color=colour, lw=0.9, label=label)
        power_ax.plot(run.t, 1e-3 * power, color=colour, lw=0.9)
        if limit is not None:
            clipped = np.abs(force) >= limit * (1.0 - SATURATION_RTOL)
            force_ax.plot(run.t[clipped], force[clipped], '.', color=colour, ms=3)
    if limit is not None:
        limit_lines(force_ax, limit, f'actuator limit {limit:g} N')
    force_ax.set_ylabel('actuator force (N)')
    power_ax.set_ylabel('actuator power (kW)')
    power_ax.set_xlabel('time (s)')
    power_ax.set_xlim(0.0, max(float(run.t[-1]) for run in active))
    for ax in (force_ax, power_ax):
        ax.grid(True, alpha=0.3)
    fig.suptitle(f'{active[0].scenario}: actuator effort')
    top_legend(force_ax)
    return save(fig, path)
