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

    """

    expected: int
    present: int
    missing: int
    gaps: int
    covered: tuple[float, float]
    known_length: bool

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
        return text + f'; INCOMPLETE: {self.missing} missing in {self.gaps} gaps{length}'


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
    gaps = int(np.count_nonzero(np.diff(bounds) > 1))
    covered = ((float(t_ns[0]) / NS_PER_S, float(t_ns[-1]) / NS_PER_S) if t_ns.size
               else (0.0, 0.0))
    return Coverage(expected, present, expected - present, gaps, covered, steps is not None)
