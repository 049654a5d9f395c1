"""
Timing of the plant's real-time loop on absolute deadlines (no ROS).

:class:`RealtimeStats` counts what cyclictest counts for its own loop: periods (here steps)
done more than one period after their deadline, and the lateness of each, as p50 / p99 /
p99.9 / max; and the jitter of the tick intervals. A run's whole figures come from
histograms of 1 us bins (:class:`LatencyHistogram`, cyclictest's own resolution), so its
memory does not grow with its length; the last :data:`RECENT` values are kept exactly for
the periodic reports.
"""

from __future__ import annotations

from collections import deque
import math
from typing import Sequence

import numpy as np

#: The values kept exactly for the periodic reports (``summary(last=...)``), per measure.
RECENT = 1000


def _format(name: str, p50: float, p99: float, p999: float, largest: float) -> dict[str, str]:
    """Return the percentiles and the max (s) as event details in ms."""
    return {f'{name}_p50_ms': f'{p50 * 1e3:.4f}', f'{name}_p99_ms': f'{p99 * 1e3:.4f}',
            f'{name}_p999_ms': f'{p999 * 1e3:.4f}', f'{name}_max_ms': f'{largest * 1e3:.4f}'}


def _percentiles(name: str, values: Sequence[float]) -> dict[str, str]:
    """p50, p99, p99.9 and max of ``|values|`` (s) in ms, as event details; none for none."""
    if not values:
        return {}
    magnitudes = np.abs(np.array(values))
    p50, p99, p999 = np.percentile(magnitudes, [50, 99, 99.9])
    return _format(name, p50, p99, p999, magnitudes.max())


class LatencyHistogram:
    """
    ``|value|`` (s) counted in bins of :attr:`RESOLUTION` up to :attr:`LIMIT`; exact max.

    The memory is fixed (:attr:`LIMIT` / :attr:`RESOLUTION` + 1 counts) however many
    values come. A value is counted in the bin of its nearest whole microsecond; values
    past :attr:`LIMIT` share the last bin, which stands for the largest value seen.
    Percentiles interpolate between ranks as numpy's default (linear) does, on the bins'
    values: within half a bin (0.5 us) of numpy's on the values themselves, below the limit.
    """

    RESOLUTION = 1e-6   # s: one bin
    LIMIT = 0.1         # s: the last bin's lower edge; later values are counted there

    def __init__(self) -> None:
        self.bins = int(round(self.LIMIT / self.RESOLUTION))
        self.counts = [0] * (self.bins + 1)
        self.count = 0
        self.largest = 0.0

    def add(self, value: float) -> None:
        """Count ``|value|`` (s)."""
        magnitude = abs(value)
        index = int(round(magnitude / self.RESOLUTION))
        self.counts[index if index < self.bins else self.bins] += 1
        self.count += 1
        if magnitude > self.largest:
            self.largest = magnitude

    def percentiles(self, percents: Sequence[float]) -> list[float]:
        """Return the ``percents`` (0-100) of the values counted (s); there must be one."""
        if not self.count:
            raise ValueError('no value counted')
        cumulative = np.cumsum(self.counts)

        def value(rank: int) -> float:
            index = int(np.searchsorted(cumulative, rank, side='right'))
            return self.largest if index >= self.bins else index * self.RESOLUTION

        result = []
        for percent in percents:
            rank = (self.count - 1) * percent / 100.0
            low = math.floor(rank)
            below, above = value(low), value(min(low + 1, self.count - 1))
            result.append(below + (rank - low) * (above - below))
        return result

    def summary(self, name: str) -> dict[str, str]:
        """p50, p99, p99.9 and max in ms as event details; none if nothing was counted."""
        if not self.count:
            return {}
        return _format(name, *self.percentiles([50, 99, 99.9]), self.largest)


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
        # s: the last RECENT tick intervals minus the period, and steps' integration behind
        # their deadlines; the whole run's are counted in the histograms.
        self.jitter: deque[float] = deque(maxlen=RECENT)
        self.lateness: deque[float] = deque(maxlen=RECENT)
        self.histograms = {'jitter': LatencyHistogram(), 'lateness': LatencyHistogram()}
        self._last_tick: float | None = None
        _percentiles('jitter', [0.0])   # numpy's first percentile call is slow: not mid-run

    def steps_due(self, now: float, start: float, done: int) -> int:
        """Record a tick at ``now`` (s); steps due by then, from ``start`` with ``done`` done."""
        if self._last_tick is not None:
            interval_error = now - self._last_tick - self.period
            self.jitter.append(interval_error)
            self.histograms['jitter'].add(interval_error)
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
        self.histograms['lateness'].add(lateness)
        if lateness > self.period:
            self.missed += 1

    def summary(self, last: int | None = None) -> dict[str, str]:
        """
        Jitter and lateness percentiles (ms, as text): the whole run's, or the ``last``.

        The whole run's come from the histograms (1 us bins); those of the ``last`` (at
        most :data:`RECENT`) values are exact.
        """
        if last is not None and not 0 < last <= RECENT:
            raise ValueError(f'last: must be in 1..{RECENT} (got {last})')
        details = {}
        for name, values in (('jitter', self.jitter), ('lateness', self.lateness)):
            details.update(self.histograms[name].summary(name) if last is None
                           else _percentiles(name, list(values)[-last:]))
        return details
