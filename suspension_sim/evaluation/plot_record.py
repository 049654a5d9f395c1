"""
A recorded run for its figures, read chunk by chunk and decimated as it is read.

``suspension plot`` draws the time responses of the whole run and the PSD of the body
acceleration over the scoring window. A figure is a few thousand pixels wide: a run of more
than :data:`DECIMATE_ABOVE` samples is read block by block (as
:func:`~suspension_sim.evaluation.bag_stream.stream_run` reads it) into :data:`BINS` bins
of consecutive samples, each drawn as its smallest and largest value (at the bin's first
and last instant), so that the line covers what the full one covers at that width; the
PSD is computed from the window's body acceleration, the only samples kept. A shorter run
is loaded whole (:func:`~suspension_sim.evaluation.analysis.load_run`), drawn as before.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from suspension_msgs_py.cdr import StateDecoder
from suspension_msgs_py.timebase import NS_PER_S
from suspension_sim.evaluation import bag_stream
from suspension_sim.evaluation.analysis import _open, bag_run_config, load_run, STATE
from suspension_sim.evaluation.coverage import Coverage
from suspension_sim.evaluation.record import RunRecord
from suspension_sim.evaluation.scores import welch_psd, window_mask
from suspension_sim.evaluation.window_stats import MassTrace

#: Bins of a decimated run: two points each, about a pixel of a wide figure.
BINS = 4000

#: Runs of more samples are decimated (a 20 s run at 1 kHz and shorter are drawn whole).
DECIMATE_ABOVE = 20_001


class Bins:
    """
    The smallest and largest value of every channel in bins of consecutive samples.

    ``per_bin`` samples a bin (the last may hold fewer), ``bins`` bins: fixed arrays, filled
    from blocks of samples in order (:meth:`add`).
    """

    def __init__(self, bins: int, per_bin: int) -> None:
        self.per_bin = per_bin
        self.low: dict[str, np.ndarray] = {}
        self.high: dict[str, np.ndarray] = {}
        self.first = np.full(bins, math.nan)
        self.last = np.full(bins, math.nan)
        self.bins = bins

    def add(self, start: int, t: np.ndarray, channels: dict[str, np.ndarray]) -> None:
        """Add samples ``start``, ``start + 1``... at ``t`` (s)."""
        ids = (start + np.arange(t.size)) // self.per_bin
        cuts = np.flatnonzero(np.diff(ids)) + 1
        heads = np.concatenate(([0], cuts))
        tails = np.concatenate((cuts, [t.size])) - 1
        touched = ids[heads]
        fresh = np.isnan(self.first[touched])
        self.first[touched[fresh]] = t[heads[fresh]]
        self.last[touched] = t[tails]
        for name, values in channels.items():
            if name not in self.low:
                self.low[name] = np.full(self.bins, math.inf)
                self.high[name] = np.full(self.bins, -math.inf)
            self.low[name][touched] = np.minimum(self.low[name][touched],
                                                 np.minimum.reduceat(values, heads))
            self.high[name][touched] = np.maximum(self.high[name][touched],
                                                  np.maximum.reduceat(values, heads))

    def decimated(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Return (t, channels): per bin its first instant with the low, its last with the high."""
        used = ~np.isnan(self.first)
        t = np.column_stack((self.first[used], self.last[used])).ravel()
        return t, {name: np.column_stack((self.low[name][used],
                                          self.high[name][used])).ravel()
                   for name in self.low}


def plot_run(path, window: tuple[float, float], sampling_rate: float) -> RunRecord:
    """
    Return the record of a bag for ``suspension plot``: whole, or decimated while read.

    Parameters
    ----------
    path : path-like
        The bag (already scored: :func:`~suspension_sim.evaluation.bag_scores.score_bags`).
    window : (float, float)
        The scoring window (s, s) the PSD is drawn over.
    sampling_rate : float
        The window's sampling rate (Hz), as the scores found it.

    Returns
    -------
    RunRecord
        A run of at most :data:`DECIMATE_ABOVE` samples as ``load_run`` returns it;
        a longer one decimated (``meta['decimated']``: the samples read) with the window's
        Welch PSD in ``meta['psd']`` ((Hz, (m/s^2)^2/Hz); None if it has too few samples).

    """
    path = Path(path)
    reader = _open(path)
    size = reader.count(STATE)
    if size <= DECIMATE_ABOVE:
        return load_run(path)
    config = bag_run_config(path, reader)
    bins = Bins(BINS, -(-size // BINS))
    acceleration = np.empty(size)
    inside = 0
    decoder, raw_events, mass = StateDecoder(), [], MassTrace()
    span = _Span()
    count = 0
    try:
        for t_ns, channels in bag_stream.state_blocks(path, reader, decoder, raw_events):
            t = t_ns / NS_PER_S
            bins.add(count, t, channels)
            kept = channels['body_acceleration'][window_mask(t, window)]
            acceleration[inside:inside + kept.size] = kept
            inside += kept.size
            span.add(t_ns)
            mass.add(t, channels['sprung_mass'])
            count += t_ns.size
    except bag_stream.NotStreamable:
        return load_run(path)       # read whole; it says what is wrong with the bag
    run = bag_stream.streamed_record(path, reader, config, decoder, raw_events, span, mass)
    t, channels = bins.decimated()
    try:
        psd = welch_psd(acceleration[:inside], sampling_rate)
    except ValueError:
        psd = None
    return RunRecord(run.scenario, run.controller, run.mass, t, channels, run.window,
                     run.source, events=run.events,
                     meta={**run.meta, 'decimated': count, 'psd': psd})


class _Span:
    """The first and last stamps read; no coverage (the scores say it, the figures not)."""

    def __init__(self) -> None:
        self.count = self.first_ns = self.last_ns = 0

    def add(self, t_ns: np.ndarray) -> None:
        if not self.count:
            self.first_ns = int(t_ns[0])
        self.count += t_ns.size
        self.last_ns = int(t_ns[-1])

    def coverage(self, steps) -> Coverage | None:
        return None
