"""
``suspension plot`` of a vehicle model other than the quarter car (the half car).

The panels come from the model's declarations, so that any model of the seam plots:

- one panel per :attr:`~suspension_sim.models.base.VehicleModel.COMFORT_CHANNELS` (the
  half car's heave and pitch accelerations, m/s^2 and rad/s^2);
- suspension travel: each corner's ``<prefix>deflection`` (mm), one line per corner
  (:meth:`~suspension_sim.models.base.VehicleModel.corners`);
- tire load: each corner's dynamic tire load over its tire's static load at the sprung
  mass of the sample (:meth:`~suspension_sim.models.base.VehicleModel.static_tire_loads`),
  unitless, -1 being a wheel that leaves the road;
- actuator force: each corner's ``<prefix>applied_force`` (N), named by its actuator
  (:attr:`~suspension_sim.models.base.VehicleModel.ACTUATORS`; corner ``i`` has actuator
  ``i``).

Each run has the colour of its controller and each corner its line style, against sim time
from the stamps; the scoring window is shaded. The title names the model and, per run,
the samples present of those expected (:class:`~suspension_sim.evaluation.coverage.Coverage`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

from matplotlib.figure import Figure
import numpy as np
from suspension_sim.evaluation.model_scores import comfort_unit
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.report.canvas import save, shade_window, top_legend
from suspension_sim.evaluation.report.runs import run_labels
from suspension_sim.models.base import VehicleModel

#: Line styles of the corners, in the model's corner order.
CORNER_STYLES = ('-', '--', '-.', ':')


@dataclass(frozen=True)
class Line:
    """One line of a panel: its label and its values (plotted unit) from a record."""

    label: str
    values: Callable[[RunRecord], np.ndarray]
    style: str = '-'


@dataclass(frozen=True)
class Panel:
    """One panel of the time figure: its axis label and its lines."""

    ylabel: str
    lines: tuple[Line, ...]


def _channel(name: str, scale: float = 1.0) -> Callable[[RunRecord], np.ndarray]:
    return lambda record: record[name] * scale


def _tire_ratio(model: type[VehicleModel], params, i: int, prefix: str
                ) -> Callable[[RunRecord], np.ndarray]:
    def ratio(record: RunRecord) -> np.ndarray:
        static = model.static_tire_loads(params, record['sprung_mass'])[i]
        return record[prefix + 'tire_load'] / static
    return ratio


def model_panels(model: type[VehicleModel], params) -> tuple[Panel, ...]:
    """
    Return the time figure's panels of ``model`` with parameters ``params``.

    Parameters
    ----------
    model : VehicleModel subclass
        The model whose declarations name the channels, corners and actuators.
    params
        One member's parameters (the corners' names, the static tire loads).

    Returns
    -------
    tuple of Panel
        A panel per comfort channel, then the corners' suspension travel (mm), tire load
        over static load (-) and actuator force (N).

    """
    corners = model.corners(params)
    if len(corners) != len(model.ACTUATORS):
        raise ValueError(f'{model.NAME}: {len(corners)} corners for '
                         f'{len(model.ACTUATORS)} actuators')
    styles = [CORNER_STYLES[i % len(CORNER_STYLES)] for i in range(len(corners))]
    panels = [Panel(f'{channel.replace("_", " ")} ({comfort_unit(channel)})',
                    (Line(channel.replace('_', ' '), _channel(channel)),))
              for channel in model.COMFORT_CHANNELS]
    panels.append(Panel('suspension travel (mm)', tuple(
        Line(corner.name, _channel(corner.prefix + 'deflection', 1e3), style)
        for corner, style in zip(corners, styles))))
    panels.append(Panel('tire load: dynamic / static (-)', tuple(
        Line(corner.name, _tire_ratio(model, params, i, corner.prefix), style)
        for i, (corner, style) in enumerate(zip(corners, styles)))))
    panels.append(Panel('actuator force (N)', tuple(
        Line(f'{corner.name} ({actuator})', _channel(corner.prefix + 'applied_force'), style)
        for corner, actuator, style in zip(corners, model.ACTUATORS, styles))))
    return tuple(panels)


def coverage_text(record: RunRecord) -> str:
    """Return the record's samples present of those expected, in one line."""
    covered = record.meta.get('coverage')
    return 'samples not counted' if covered is None else covered.describe()


def model_time_figure(path: Path, runs: Sequence[RunRecord], model: type[VehicleModel],
                      params, colours: Mapping[str, str]) -> str:
    """
    Draw the model's panels (:func:`model_panels`) of ``runs`` over sim time into ``path``.

    Every run is of ``model``; the title names the model, the scenarios and each run's
    coverage. Returns the path written.
    """
    panels = model_panels(model, params)
    fig = Figure(figsize=(9.0, 1.4 + 2.0 * len(panels)), layout='constrained')
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    labels = run_labels(runs)
    for i, (ax, panel) in enumerate(zip(axes, panels)):
        shade_window(ax, runs[0], label=i == 0)
        for run, label in zip(runs, labels):
            for line in panel.lines:
                name = label if len(panel.lines) == 1 else f'{label}, {line.label}'
                ax.plot(run.t, line.values(run), line.style, label=name,
                        color=colours[run.controller], lw=1.1)
        ax.axhline(0.0, color='#999999', lw=0.6, zorder=0)
        ax.set_ylabel(panel.ylabel)
        ax.grid(True, alpha=0.3)
        top_legend(ax, 4)
    axes[-1].set_xlabel('sim time (s)')
    axes[-1].set_xlim(0.0, max(float(run.t[-1]) for run in runs))
    scenarios = ', '.join(dict.fromkeys(run.scenario for run in runs))
    counted = '\n'.join(f'{label}: {coverage_text(run)}' for run, label in zip(runs, labels))
    fig.suptitle(f'{model.NAME}: {scenarios}: time responses (scoring window shaded)\n'
                 f'{counted}')
    return save(fig, path)
