"""
A model's road tracks in time: each track's delay behind the first, and its road.

Track ``i`` lies ``offset_i`` (m) behind the first
(:meth:`~suspension_sim.models.base.VehicleModel.track_offsets`, the half car's rear the
wheelbase), so its wheel meets each road point ``offset_i / v`` seconds later at the
vehicle's speed ``v``: the road's height at ``t - offset_i / v``. The in-process runner
(:mod:`suspension_sim.evaluation.model_run`) and the road node both read the tracks here.
"""

from __future__ import annotations

import numpy as np
from suspension_sim.models.base import VehicleModel
from suspension_sim.roads import Road


class DelayedRoad(Road):
    """The road ``delay`` seconds later: ``road(t - delay)``, a wheel behind the first."""

    def __init__(self, road: Road, delay: float) -> None:
        self.road = road
        self.delay = delay
        self.ARRAYS = road.ARRAYS

    def __call__(self, t):
        return self.road(t - self.delay)


def track_delays(model: type[VehicleModel], params, speed: float | None) -> tuple:
    """
    Return each track's delay (s) behind the first: its offset (m) over ``speed`` (m/s).

    A ValueError when a track lies behind the first and no speed is known.
    """
    offsets = model.track_offsets(params)
    if speed is None:
        if any(np.any(np.asarray(offset) != 0.0) for offset in offsets):
            raise ValueError(f'{model.NAME} has tracks behind the first, and the scenario '
                             'gives no vehicle speed (a "speed" in m/s in its file)')
        return tuple(0.0 for _ in offsets)
    if not speed > 0.0:
        raise ValueError(f'the vehicle speed must be positive, got {speed!r} m/s')
    return tuple(offset / speed for offset in offsets)


def track_road(road: Road, delay: float) -> Road:
    """Return the road a track with ``delay`` (s) meets: ``road`` itself for the first."""
    return road if delay == 0.0 else DelayedRoad(road, delay)
