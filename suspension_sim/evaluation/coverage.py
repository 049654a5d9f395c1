"""
How complete a recorded run is: the samples expected against those present, and the gaps.

A plant publishes one state per step, from sample 0 to the last step. A recorder that
started late, a crash that lost a chunk or a repaired bag leaves some out; the scores of
such a run are over fewer samples than its window promises. :func:`coverage` says which,
so that every output can say it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from suspension_msgs_py.timebase import NS_PER_S


@dataclass(frozen=True)
class Coverage:
    """
    The samples of one run: expected, present, missing, and the time they cover.

    Attributes
    ----------
    expected : int
        Samples the run should have: the plant's steps + 1 (sample 0 to the last), from its
        ``started`` event; without one, those between the first and last stamp present.
    present : int
        Distinct samples present.
    missing : int
        ``expected - present``.
    gaps : int
        Runs of consecutive missing samples (one at the start or the end counts).
    covered : tuple of float
        First and last stamp present (s).
    known_length : bool
        Whether ``expected`` comes from the plant (True) or only from the stamps present.
    missing_ranges : tuple of (float, float)
        Each gap as the stamps (s) of its first and last missing sample.
    step : float
        The plant's step (s).

    """

    expected: int
    present: int
    missing: int
    gaps: int
    covered: tuple[float, float]
    known_length: bool
    missing_ranges: tuple[tuple[float, float], ...] = ()
    step: float = 0.0

    @property
    def complete(self) -> bool:
        """Return True when no sample is missing."""
        return self.missing == 0

    def describe(self) -> str:
        """Describe in one line: present of expected samples, the gaps, the time covered."""
        lo, hi = self.covered
        text = (f'{self.present} of {self.expected} samples, covering {lo:g}..{hi:g} s')
        if self.complete:
            return text + ', complete'
        length = '' if self.known_length else ' (run length unknown: no started event)'
        return (text + f'; INCOMPLETE: {self.missing} missing in {self.gaps} gaps{length}'
                f' ({self.describe_ranges()})')

    def describe_ranges(self, most: int = 4) -> str:
        """Return the missing time ranges as text (``'0.271..0.543 s, 2.9..3 s'``)."""
        shown = [f'{lo:.6g}..{hi:.6g} s' for lo, hi in self.missing_ranges[:most]]
        more = len(self.missing_ranges) - most
        return ', '.join(shown + ([f'and {more} more'] if more > 0 else [])) or 'none'

    def interior_gaps(self) -> tuple[tuple[float, float], ...]:
        """Return the gaps between two samples present (scoring across one is wrong)."""
        lo, hi = self.covered
        return tuple((a, b) for a, b in self.missing_ranges if a > lo and b < hi)

    def interior_gap_ranges(self) -> str:
        """Return the first four gaps between samples present as text (``'0.2..0.3 s'``)."""
        return ', '.join(f'{lo:.6g}..{hi:.6g} s' for lo, hi in self.interior_gaps()[:4])

    def describe_interior_gaps(self) -> str | None:
        """Return ``'N samples missing between others (ranges)'``; None without such gaps."""
        if not self.interior_gaps():
            return None
        return f'{self.missing} samples missing between others ({self.interior_gap_ranges()})'

    def expected_in(self, window: tuple[float, float]) -> int:
        """Return the samples the run should have with stamps inside ``window`` (s)."""
        if not self.step > 0:
            return 0
        first, last = self._index_span()
        lo = max(first, int(np.ceil(window[0] / self.step - 1e-6)))
        hi = min(last, int(np.floor(window[1] / self.step + 1e-6)))
        return max(0, hi - lo + 1)

    def _index_span(self) -> tuple[int, int]:
        if self.known_length:
            return 0, self.expected - 1
        lo = int(round(self.covered[0] / self.step))
        return lo, lo + self.expected - 1


def longest_stretch(t: np.ndarray, step: float,
                    window: tuple[float, float] | None = None) -> tuple[float, float] | None:
    """
    Return the first and last stamp (s) of the longest run of samples without a gap.

    Among the samples ``t`` (s, increasing) inside ``window`` (all without one); a gap is
    a spacing above 1.5 ``step``. The earliest of equally long runs; None without samples.
    """
    t = np.asarray(t, dtype=float)
    if window is not None:
        t = t[(t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)]
    if t.size == 0:
        return None
    breaks = np.flatnonzero(np.diff(t) > 1.5 * step)
    starts = np.concatenate(([0], breaks + 1))
    ends = np.concatenate((breaks, [t.size - 1]))
    best = int(np.argmax(ends - starts))
    return float(t[starts[best]]), float(t[ends[best]])


def coverage(t_ns: np.ndarray, step_ns: int, steps: int | None = None) -> Coverage:
    """
    Count the samples of a run whose distinct, sorted state stamps are ``t_ns`` (int ns).

    Parameters
    ----------
    t_ns : numpy.ndarray
        The stamps present, increasing, each once (ns).
    step_ns : int
        The plant's step (ns): sample k is stamped ``k * step_ns``.
    steps : int, optional
        The plant's number of steps (its ``started`` event); None if unknown.

    Returns
    -------
    Coverage
        Expected and present samples, gaps and the time covered.

    """
    t_ns = np.asarray(t_ns, dtype=np.int64)
    index = t_ns // step_ns
    if steps is None:
        first, last = (int(index[0]), int(index[-1])) if index.size else (0, -1)
    else:
        first, last = 0, int(steps)
    index = index[(index >= first) & (index <= last)]
    expected = last - first + 1
    present = int(index.size)
    # A gap is a missing run: between two present samples, or before the first / after the
    # last present one.
    bounds = np.concatenate(([first - 1], index, [last + 1]))
    jumps = np.flatnonzero(np.diff(bounds) > 1)
    step = step_ns / NS_PER_S
    ranges = tuple(((int(bounds[i]) + 1) * step, (int(bounds[i + 1]) - 1) * step)
                   for i in jumps.tolist())
    covered = ((float(t_ns[0]) / NS_PER_S, float(t_ns[-1]) / NS_PER_S) if t_ns.size
               else (0.0, 0.0))
    return Coverage(expected, present, expected - present, int(jumps.size), covered,
                    steps is not None, ranges, step)
