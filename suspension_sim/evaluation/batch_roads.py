"""
Roads evaluated on the whole road grid at once, for the batched simulator.

:func:`road_table` gives the height (m) and vertical velocity (m/s) of a road at the grid
instants ``i * interval`` (s), ``i = 0 .. count - 1``: the same instants, and the same
formulas, as :func:`suspension_sim.roads.road_on_grid` evaluates one at a time, so a batched
run sees the road of the scalar run (up to the last bit of ``sin``, ``cos``).
:func:`road_from_spec` builds a road from a scenario's road mapping with some fields
replaced (the seed, class or speed of a study run).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from suspension_msgs_py.config import Fields
from suspension_sim.roads import (BumpRoad, IsoRandomRoad, parse_road, Road, road_on_grid,
                                  SineRoad, ZeroRoad)


def grid_times(count: int, interval: float) -> np.ndarray:
    """``i * interval`` (s) for ``i = 0 .. count - 1``, as the scalar runners compute them."""
    return np.arange(count, dtype=float) * interval


def _bump(road: BumpRoad, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    tau = t - road.start
    inside = (tau >= 0.0) & (tau <= road.duration)
    phase = road._omega * tau
    height = np.where(inside, road.half_height * (1.0 - np.cos(phase)), 0.0)
    velocity = np.where(inside, road.half_height * road._omega * np.sin(phase), 0.0)
    return height, velocity


def _sine(road: SineRoad, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    phase = road._omega * t
    return road.amplitude * np.sin(phase), road.amplitude * road._omega * np.cos(phase)


def _iso(road: IsoRandomRoad, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.where(t <= 0.0, 0.0, t)
    position = t / road.sample_interval
    segment = np.maximum(np.ceil(position - 1e-9).astype(np.int64) - 1, 0)
    # The road's own generator extends its grid block by block: the values do not depend
    # on how far it is queried.
    grid = road.grid((int(segment.max()) + 1) * road.sample_interval)
    while grid.size < int(segment.max()) + 2:
        grid = road.grid((grid.size + 1) * road.sample_interval)
    x0 = grid[segment]
    x1 = grid[segment + 1]
    slope = (x1 - x0) / road.sample_interval
    return x0 + slope * (t - segment * road.sample_interval), slope


def road_table(road: Road, count: int, interval: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Heights (m) and velocities (m/s) of ``road`` at ``i * interval``, shape ``(count,)``.

    Parameters
    ----------
    road : Road
        Any road; the project's road kinds are evaluated vectorised, any other one sample
        at a time through :func:`~suspension_sim.roads.road_on_grid`.
    count : int
        Number of grid instants.
    interval : float
        Grid spacing (s), :func:`~suspension_sim.plant.grid_interval`.

    """
    t = grid_times(count, interval)
    if type(road) is ZeroRoad:
        return np.zeros(count), np.zeros(count)
    if type(road) is BumpRoad:
        return _bump(road, t)
    if type(road) is SineRoad:
        return _sine(road, t)
    if type(road) is IsoRandomRoad:
        return _iso(road, t)
    heights, velocities = road_on_grid(road, 0, count, interval)
    return np.asarray(heights, dtype=float), np.asarray(velocities, dtype=float)


def road_from_spec(spec: Mapping[str, Any], source: str = 'road', **changes: Any) -> Road:
    """
    Return a road from a scenario's road mapping with ``changes`` applied (validated).

    For instance ``road_from_spec(scenario.road_spec, seed=7)`` is the scenario's random
    road with another seed; ``class`` may be given as ``road_class``.
    """
    data = dict(spec)
    if 'road_class' in changes:
        data.pop('gq', None)
        data['class'] = changes.pop('road_class')
    data.update(changes)
    return parse_road(Fields(data, source, 'road'))
