"""
``suspension plot BAG... [--out DIR] [--window A:B]``: figures of any recorded runs.

Each bag is loaded and scored as ``suspension score`` does (the gains against the passive
run of the same road among the bags given), then drawn by the report's figure module: the
time responses (body acceleration, deflection, dynamic tire load, actuator force, road),
the PSD of the body acceleration and, when a passive bag is among them, the gains. A long
run is read chunk by chunk and decimated as it is read
(:mod:`~suspension_sim.evaluation.plot_record`): memory does not grow with the bag but by
the window's body acceleration.
"""

from __future__ import annotations

import os
from pathlib import Path
import sys
from typing import Sequence

from suspension_msgs_py.config import ConfigError
from suspension_sim.evaluation.bag_scores import score_bags
from suspension_sim.evaluation.plot_record import plot_run
from suspension_sim.evaluation.report.figures import draw_run_figures
from suspension_sim.evaluation.report.runs import controller_colours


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
