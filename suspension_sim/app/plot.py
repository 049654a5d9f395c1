"""
``suspension plot BAG... [--out DIR] [--window A:B]``: figures of any recorded runs.

Each bag is loaded and scored as ``suspension score`` does (the gains against the passive
run of the same road among the bags given), then drawn by the report's figure module: the
time responses (body acceleration, deflection, dynamic tire load, actuator force, road),
the PSD of the body acceleration and, when a passive bag is among them, the gains. A long
run is read chunk by chunk and decimated as it is read
(:mod:`~suspension_sim.evaluation.plot_record`): memory does not grow with the bag but by
the window's body acceleration.

A bag of another vehicle model (the half car: its plant's ``started`` event names it) is
drawn from the model's own declarations instead
(:mod:`~suspension_sim.evaluation.report.model_figures`): ``plot_<model>_time.png``, its
comfort accelerations and per corner the suspension travel, the tire load over the static
load and the actuator force. Bags of two models are plotted apart.
"""

from __future__ import annotations

import os
from pathlib import Path
import sys
from typing import Sequence

from suspension_msgs_py.config import ConfigError
from suspension_sim.evaluation.bag_scores import score_bags
from suspension_sim.evaluation.model_bags import (bag_model, load_model_run, ModelBagError,
                                                  refuse_gaps)
from suspension_sim.evaluation.plot_record import plot_run
from suspension_sim.evaluation.report.figures import draw_run_figures
from suspension_sim.evaluation.report.model_figures import model_time_figure
from suspension_sim.evaluation.report.runs import controller_colours
from suspension_sim.models.registry import model_class


def parse_window(text: str | None) -> tuple[float, float] | None:
    """``A:B`` (s) as ``(A, B)``; None for None. ConfigError unless ``0 <= A < B``."""
    if text is None:
        return None
    start, sep, end = text.partition(':')
    try:
        window = (float(start), float(end))
    except ValueError:
        window = None
    if not sep or window is None or not 0.0 <= window[0] < window[1]:
        raise ConfigError(f'--window {text!r}: expected A:B in seconds with 0 <= A < B')
    return window


def plot_bags(paths: Sequence[str | os.PathLike], out: str | os.PathLike,
              window: tuple[float, float] | None = None) -> list[str]:
    """Draw the figures of the runs in ``paths`` into ``out``; return the files written."""
    models = [path for path in paths if bag_model(path)]
    if models:
        if len(models) < len(paths):
            raise ModelBagError('plot the bags of another model than the quarter car '
                                f'({", ".join(map(str, models))}) apart')
        return plot_model_bags(models, out, window)
    runs = []
    for score in score_bags(paths, window=window):
        if score.config_note:       # an older bag: drawn with today's configuration folder
            print(f'suspension plot: note: {score.config_note}', file=sys.stderr)
        run = plot_run(score.path, score.window, score.sampling_rate)
        run.window = score.window
        run.scores = score.scores
        run.meta['performance_gains'] = score.gains
        runs.append(run)
    return draw_run_figures(Path(out), runs, controller_colours(r.controller for r in runs))


def plot_model_bags(paths: Sequence[str | os.PathLike], out: str | os.PathLike,
                    window: tuple[float, float] | None = None) -> list[str]:
    """
    Draw the time responses of bags of one vehicle model other than the quarter car.

    Each bag's samples are counted against the plant's steps: a bag with samples missing
    between others is refused, as the quarter car's plot refuses it (the lines would run
    across the gap); one missing samples at its start or end is drawn, its title and a note
    saying how many. ``window`` (s, s) replaces the scenario's scoring window shaded.
    Returns the files written.
    """
    runs = [load_model_run(path) for path in paths]
    names = sorted({run.model for run in runs})
    if len(names) > 1:
        raise ModelBagError(f'plot the bags of each model apart (models {", ".join(names)})')
    for run in runs:
        refuse_gaps(run, 'the lines would run across a gap')
        if run.meta['config_note']:     # an older bag: drawn with today's configuration
            print(f"suspension plot: note: {run.meta['config_note']}", file=sys.stderr)
        covered = run.meta['coverage']
        if not covered.complete:
            print(f'suspension plot: note: {run.source}: {covered.describe()}', file=sys.stderr)
        if window is not None:
            run.window = window
    model = model_class(names[0])
    target = Path(out)
    target.mkdir(parents=True, exist_ok=True)
    return [model_time_figure(target / f'plot_{model.NAME}_time.png', runs, model,
                              runs[0].meta['params'],
                              controller_colours(run.controller for run in runs))]
