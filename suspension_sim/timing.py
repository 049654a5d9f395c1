"""
Timing of the plant's real-time loop on absolute deadlines (no ROS).

:class:`RealtimeStats` counts what cyclictest counts for its own loop: periods (here steps)
done more than one period after their deadline, and the lateness of each, as p50 / p99 /
p99.9 / max; and the jitter of the tick intervals.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np


def _percentiles(name: str, values: Sequence[float]) -> dict[str, str]:
    """p50, p99, p99.9 and max of ``|values|`` (s) in ms, as event details; none for none."""
    if not values:
        return {}
    ms = np.abs(np.array(values)) * 1e3
    p50, p99, p999 = np.percentile(ms, [50, 99, 99.9])
    return {f'{name}_p50_ms': f'{p50:.4f}', f'{name}_p99_ms': f'{p99:.4f}',
            f'{name}_p999_ms': f'{p999:.4f}', f'{name}_max_ms': f'{ms.max():.4f}'}


class RealtimeStats:
    """
    Timing of the real-time loop on absolute deadlines: late wakes, missed steps, lateness.

    Step ``k`` is due at its deadline ``start + (k + 1) period``: the loop integrates it
    then, with the command that answered sample ``k`` by then. A step done more than one
    period after its deadline is a missed step (the plant's own miss: it came after the
    next step's deadline), as cyclictest counts a period later than one interval.

    Parameters
    ----------
    period : float
        The step period (s of wall time) the ticks should keep.

    """

    def __init__(self, period: float) -> None:
        self.period = period
        self.late = 0           # ticks that found more than one step due
        self.missed = 0         # steps done more than one period after their deadline
        self.jitter: list[float] = []       # s: each tick interval minus the period
        self.lateness: list[float] = []     # s: each step's integration behind its deadline
        self._last_tick: float | None = None
        _percentiles('jitter', [0.0])   # numpy's first percentile call is slow: not mid-run

    def steps_due(self, now: float, start: float, done: int) -> int:
        """Record a tick at ``now`` (s); steps due by then, from ``start`` with ``done`` done."""
        if self._last_tick is not None:
            self.jitter.append(now - self._last_tick - self.period)
        self._last_tick = now
        # Every deadline passed by now: a wake-up a few ns early (float rounding of the
        # absolute deadline) still finds its step due.
        behind = int(math.floor((now - start) / self.period + 1e-6)) - done
        if behind > 1:
            self.late += 1
        return behind

    def step_done(self, now: float, start: float, k: int) -> None:
        """Record step ``k`` integrated at ``now``: its deadline is ``start + (k + 1) period``."""
        lateness = now - start - (k + 1) * self.period
        self.lateness.append(lateness)
        if lateness > self.period:
            self.missed += 1

    def summary(self, last: int | None = None) -> dict[str, str]:
        """Jitter and lateness percentiles (ms, as text), over the ``last`` entries if given."""
        details = {}
        for name, values in (('jitter', self.jitter), ('lateness', self.lateness)):
            details.update(_percentiles(name, values[-last:] if last else values))
        return details
