"""
A recorded run scored chunk by chunk: memory bounded whatever the length of the bag.

:func:`stream_run` reads the bag's state and events topics one MCAP chunk at a time
(:meth:`~suspension_msgs_py.bag.BagReader.iter_topics`), decodes each block of states
(:meth:`~suspension_msgs_py.cdr.StateDecoder.take`) and accumulates every score over the
scoring window and over the whole run (:class:`~.window_stats.WindowStats`). What it keeps
per sample is the body acceleration, one float64, in a temporary file
(:class:`~.long_records.SampleFile`): the Wk-weighted rms and the spectrum are DFTs over
the window, exact only on its samples, and a long window's are computed a block of bins
at a time from that file (:mod:`~.long_records`). The rest is a fixed amount: the
statistics, a block of decoded states, the events, the gaps found.

A bag this pass cannot take exactly as :func:`~.analysis.load_run` does raises
:class:`NotStreamable`, and the caller reads it whole: a file without its chunk index or
with damage, states out of stamp order across chunks, a stamp repeated with other values,
a stamp beyond the plant's last step, a state that does not decode. (Samples missing
between others are refused as ``score_run`` refuses them; ``--salvage`` reads whole.)
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any, Callable

import numpy as np
from suspension_msgs_py.bag import BagError, Unindexed
from suspension_msgs_py.cdr import decode_events, StateDecoder
from suspension_msgs_py.timebase import NS_PER_S, seconds_to_ns
from suspension_sim.evaluation.analysis import (_controller_label, _details, _first, _open,
                                                _window, AnalysisError, bag_run_config,
                                                EVENTS, STATE, UNKNOWN_SCENARIO)
from suspension_sim.evaluation.coverage import Coverage
from suspension_sim.evaluation.long_records import is_long, SampleFile
from suspension_sim.evaluation.record import REQUIRED_CHANNELS, RunRecord
from suspension_sim.evaluation.salvage import partial_windows
from suspension_sim.evaluation.scores import acceleration_spectrum, window_mask
from suspension_sim.evaluation.window_stats import MassTrace, WindowStats
from suspension_sim.params import load_plant

#: Decoded states gathered before they are scored (about 1.5 MB of 12 channels): few numpy
#: calls per sample, whatever the chunk size.
BLOCK_STATES = 1 << 14

#: The channels that are digested over the window to find a run's passive partner.
PARTNER_CHANNELS = ('road_height', 'sprung_mass')


class NotStreamable(Exception):
    """This bag is read whole instead (see the module docstring for which)."""


def state_blocks(path: Path, reader, decoder: StateDecoder, events: list):
    """
    Yield blocks of states ``(t_ns, channels)``: stamp order, each stamp once.

    Events are appended to ``events`` as ``(log time, order, CDR bytes)`` as they come.
    """
    previous: tuple[int, np.ndarray] | None = None
    pending: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
    held = 0
    try:
        for part in reader.iter_topics([STATE, EVENTS], rows=[STATE]):
            for message in part[EVENTS].messages if EVENTS in part else ():
                events.append((message.log_time_ns, len(events), message.data))
            data = part.get(STATE)
            if data is None:
                continue
            for rows in data.rows:
                decoder.add_rows(rows)
            decoder.add_messages([m.data for m in data.messages])
            t_ns, channels = decoder.take()
            if not t_ns.size:
                continue
            t_ns, channels = _one_per_stamp(t_ns, channels)
            values = np.column_stack([channels[name] for name in channels])
            if previous is not None:
                if t_ns[0] < previous[0]:
                    raise NotStreamable('states out of stamp order across chunks')
                if t_ns[0] == previous[0]:
                    if not np.array_equal(values[0], previous[1], equal_nan=True):
                        raise NotStreamable('a stamp repeated with other values')
                    t_ns, values = t_ns[1:], values[1:]
                    channels = {name: channels[name][1:] for name in channels}
                    if not t_ns.size:
                        continue
            previous = (int(t_ns[-1]), values[-1].copy())
            pending.append((t_ns, channels))
            held += t_ns.size
            if held >= BLOCK_STATES:
                yield _joined(pending)
                pending, held = [], 0
    except (Unindexed, BagError, ValueError, UnicodeDecodeError) as exc:
        raise NotStreamable(str(exc)) from None
    if pending:
        yield _joined(pending)


def _joined(parts):
    if len(parts) == 1:
        return parts[0]
    return (np.concatenate([t for t, _ in parts]),
            {name: np.concatenate([c[name] for _, c in parts]) for name in parts[0][1]})


def _one_per_stamp(t_ns: np.ndarray, channels: dict[str, np.ndarray]):
    """One chunk's states in stamp order, each stamp once (as ``load_run`` orders them)."""
    if t_ns.size < 2 or np.all(np.diff(t_ns) > 0):
        return t_ns, channels
    order = np.argsort(t_ns, kind='stable')
    t_ns = t_ns[order]
    values = np.column_stack([channels[name][order] for name in channels])
    same = np.flatnonzero(np.diff(t_ns) == 0)
    if not np.array_equal(values[same], values[same + 1], equal_nan=True):
        raise NotStreamable('a stamp repeated with other values')
    keep = np.ones(t_ns.size, dtype=bool)
    keep[same + 1] = False
    return t_ns[keep], {name: values[keep, i] for i, name in enumerate(channels)}


class StampGaps:
    """The coverage of :func:`~.coverage.coverage`, gathered from blocks of stamps."""

    def __init__(self, step_ns: int) -> None:
        self.step_ns = step_ns
        self.count = 0
        self.first_index = self.last_index = 0
        self.first_ns = self.last_ns = 0
        self.jumps: list[tuple[int, int]] = []      # present indexes on both sides of a gap

    def add(self, t_ns: np.ndarray) -> None:
        """Add the next stamps (ns, increasing, after those added so far)."""
        index = t_ns // self.step_ns
        if self.count:
            index = np.concatenate(([self.last_index], index))
        else:
            self.first_index, self.first_ns = int(index[0]), int(t_ns[0])
        jumps = np.flatnonzero(np.diff(index) > 1)
        self.jumps += [(int(index[i]), int(index[i + 1])) for i in jumps.tolist()]
        self.count += t_ns.size
        self.last_index, self.last_ns = int(index[-1]), int(t_ns[-1])

    def coverage(self, steps: int | None) -> Coverage:
        """Return the coverage for a plant of ``steps`` steps (None: unknown)."""
        first, last = ((self.first_index, self.last_index) if steps is None
                       else (0, int(steps)))
        if self.first_index < first or self.last_index > last:
            raise NotStreamable("stamps beyond the plant's steps")
        bounds = ([(first - 1, self.first_index)] + self.jumps
                  + [(self.last_index, last + 1)])
        step = self.step_ns / NS_PER_S
        ranges = tuple(((a + 1) * step, (b - 1) * step) for a, b in bounds if b - a > 1)
        return Coverage(last - first + 1, self.count, last - first + 1 - self.count,
                        len(ranges), (float(self.first_ns) / NS_PER_S,
                                      float(self.last_ns) / NS_PER_S),
                        steps is not None, ranges, step)


class Digest:
    """Digests of the stamps and :data:`PARTNER_CHANNELS` inside a window (compared)."""

    def __init__(self, window) -> None:
        self.window = window
        self.parts = [hashlib.blake2b() for _ in range(1 + len(PARTNER_CHANNELS))]
        self.nan = False

    def add(self, t_ns: np.ndarray, t: np.ndarray, channels: dict[str, np.ndarray]) -> None:
        inside = window_mask(t, self.window)
        self.parts[0].update(np.ascontiguousarray(t_ns[inside]).tobytes())
        for part, name in zip(self.parts[1:], PARTNER_CHANNELS):
            values = channels[name][inside] + 0.0       # -0.0 equals 0.0, as with ==
            self.nan = self.nan or bool(np.isnan(values).any())
            part.update(values.tobytes())

    def value(self) -> tuple | None:
        """Return the digests; None when a value is NaN (equal to nothing, as with ==)."""
        return None if self.nan else tuple(part.digest() for part in self.parts)


def window_digest(path: Path, window) -> tuple | None:
    """Return the digests of :class:`Digest` of a bag over ``window``, read chunk by chunk."""
    reader = _open(path)
    digest = Digest(window)
    for t_ns, channels in state_blocks(path, reader, StateDecoder(), []):
        digest.add(t_ns, t_ns / NS_PER_S, channels)
    return digest.value()


def stream_run(path, resolve: Callable[[RunRecord], tuple[Any, Any]],
               window: tuple[float, float] | None = None) -> tuple[RunRecord, dict]:
    """
    Score a bag in one pass over its chunks; return its record (no samples) and scores.

    Parameters
    ----------
    path : path-like
        The bag.
    resolve : callable
        Called with the record so far (its events, its run configuration) once the
        scenario can be known: returns ``(scenario, plant)`` to score with (AnalysisError
        if there is none), as ``score_bags`` chooses them.
    window : (float, float), optional
        The scoring window (s, s) instead of the scenario's.

    Returns
    -------
    (RunRecord, dict)
        The record as :func:`~.analysis.load_run` returns it but with no samples (``t``
        and the channels empty; ``meta['streamed']`` True, ``meta['window_digest']`` for
        the partner search), and :func:`~.bag_scores.score_run`'s dict.

    Raises
    ------
    NotStreamable
        For a bag to be read whole (the module docstring says which).
    AnalysisError
        As ``load_run`` and ``score_run`` raise it.

    """
    path = Path(path)
    reader, config, step_ns = _opened(path)
    acceleration = SampleFile()
    try:
        return _stream(path, reader, config, step_ns, resolve, window, acceleration)
    finally:
        acceleration.close()


def _opened(path: Path) -> tuple:
    """Return the bag's reader, its run configuration (or None) and its plant's step (ns)."""
    reader = _open(path)
    config = bag_run_config(path, reader)
    return reader, config, seconds_to_ns((config.plant if config is not None
                                          else load_plant()).step)


def _decoded(raw_events: list) -> list[dict]:
    """Return the events gathered as ``(log time, order, CDR)``, decoded, in log order."""
    return [e for *_, data in sorted(raw_events, key=lambda item: item[:2])
            for e in decode_events(data)]


def _stream(path: Path, reader, config, step_ns: int, resolve, window,
            acceleration: SampleFile) -> tuple[RunRecord, dict]:
    decoder = StateDecoder()
    raw_events: list = []
    gaps, mass = StampGaps(step_ns), MassTrace()
    held: list = []           # blocks that came before the scenario (and window) was known
    stats: list[WindowStats] = []
    digest: Digest | None = None
    scored = None
    count = 0

    def record() -> RunRecord:
        return streamed_record(path, reader, config, decoder, raw_events, gaps, mass)

    def consume(start, t_ns, channels):
        t = t_ns / NS_PER_S
        for stat in stats:
            stat.add(start, t, channels)
        digest.add(t_ns, t, channels)

    for t_ns, channels in state_blocks(path, reader, decoder, raw_events):
        if not count:
            missing = [name for name in REQUIRED_CHANNELS if name not in channels]
            if missing:
                raise AnalysisError(f'{path}: {STATE} lacks the channels '
                                    f'{", ".join(missing)} (has {", ".join(channels)}): a '
                                    f'foreign state layout')
        acceleration.append(channels['body_acceleration'])
        gaps.add(t_ns)
        mass.add(t_ns / NS_PER_S, channels['sprung_mass'])
        if scored is None and (config is not None or _started(raw_events)):
            scored = _begin(resolve(record()), window, channels, stats)
            digest = Digest(scored['window'])
            for block in held:
                consume(*block)
            held = []
        if scored is None:
            held.append((count, t_ns, channels))
        else:
            consume(count, t_ns, channels)
        count += t_ns.size
    if not count:
        raise AnalysisError(f'{path}: no message on {STATE}')
    run = record()
    if scored is None:
        scored = _begin(resolve(run), window, channels, stats)
        digest = Digest(scored['window'])
        for block in held:
            consume(*block)
    # Refused with the reason (no salvage here): samples missing between others.
    partial_windows(run, scored['window'], False)
    run.meta['window_digest'] = (scored['window'], digest.value())
    return run, _finish(run, scored, stats, acceleration)


def _started(raw_events: list) -> bool:
    return any(e['kind'] == 'started' and e['node'] == 'plant'
               for *_, data in raw_events for e in decode_events(data))


def _begin(resolved, window, channels, stats: list) -> dict:
    """Start the two windows' statistics: the scoring window's and the whole run's."""
    scenario, plant = resolved
    if window is None:
        window = (scenario.score_start, scenario.score_end)
    actuator = all(name in channels
                   for name in ('applied_force', 'body_velocity', 'wheel_velocity'))
    stats += [WindowStats(window, plant, actuator), WindowStats(None, plant, actuator)]
    return {'window': window, 'scenario': scenario, 'plant': plant}


def _in_memory(samples: SampleFile):
    """Return the samples as an array if numpy transforms them whole (as before), else as is."""
    return samples if is_long(samples) else samples.read()


def _finish(run: RunRecord, scored: dict, stats: list[WindowStats],
            acceleration: SampleFile) -> dict:
    """Return ``score_run``'s dict from the statistics of both windows."""
    inside, whole = stats
    window = scored['window']
    try:
        if not inside.count:
            raise ValueError('no samples in the scoring window')
        acc = _in_memory(acceleration[inside.first:inside.first + inside.count])
        scores = inside.scores(acc)
        full_run = (dict(scores) if inside.count == whole.count
                    else whole.scores(_in_memory(acceleration)))
        fs = inside.sampling_rate()
        frequency, magnitude = acceleration_spectrum(acc, fs, 10.0)
    except ValueError as exc:
        raise AnalysisError(f'{run.source}: cannot score over {window[0]:g}..{window[1]:g} '
                            f's: {exc}') from None
    return {'scores': scores, 'full_run': full_run,
            'fft': {'frequency': frequency, 'magnitude': magnitude},
            'window': window, 'scored_span': inside.span, 'sampling_rate': fs,
            'samples': inside.count, 'states': whole.count,
            'counts': dict(run.meta['topic_counts']), 'coverage': run.meta['coverage']}


def streamed_record(path: Path, reader, config, decoder: StateDecoder, raw_events: list,
                    gaps: StampGaps, mass: MassTrace) -> RunRecord:
    """Return the record ``load_run`` would return, without its samples."""
    events = _decoded(raw_events)
    started = _first(events, 'started', 'plant')
    gains = _details(_first(events, 'controller_active'))
    law = gains.pop('controller', None)
    switches = [{'t': e['t'], **_details(e)} for e in events if e['kind'] == 'controller_switch']
    finished = _first(events, 'finished', 'plant')
    scenario = _details(started).get('scenario')
    steps = _details(started).get('steps')
    covered = gaps.coverage(None if steps is None else int(steps)) if gaps.count else None
    span = np.array([gaps.first_ns, gaps.last_ns]) / NS_PER_S
    empty = np.empty(0)
    return RunRecord(
        scenario=UNKNOWN_SCENARIO if scenario is None else scenario,
        controller=_controller_label(law, switches), mass=mass.describe(), t=empty,
        channels={name: empty for name in REQUIRED_CHANNELS},
        window=_window(scenario, span, config), source=str(path), events=events,
        counts={} if covered is None else {
            'expected_samples': covered.expected, 'missing_samples': covered.missing,
            'gaps': covered.gaps},
        meta={'coverage': covered, 'path': path, 'law': law, 'controller_gains': gains,
              'switches': switches, 'topic_counts': reader.counts(), 'started': started,
              'finished': None if finished is None else _details(finished),
              'vectorised': decoder.vectorised, 'parsed': decoder.parsed,
              'damage': reader.damage, 'run_config': config, 'streamed': True,
              'samples': gaps.count, 'span': (float(span[0]), float(span[1]))})


def stream_coverage(path) -> Coverage:
    """
    Return the coverage of a bag's states (``load_run``'s ``meta['coverage']``), in one pass.

    Only the stamps are kept, a block at a time, so ``suspension bag info`` counts the
    samples of a bag of any length in a fixed amount of memory. NotStreamable as
    :func:`stream_run` raises it (and for a bag with no state), AnalysisError for a bag
    that is not a recorded run.
    """
    path = Path(path)
    reader, _, step_ns = _opened(path)
    gaps = StampGaps(step_ns)
    raw_events: list = []
    for t_ns, _ in state_blocks(path, reader, StateDecoder(), raw_events):
        gaps.add(t_ns)
    if not gaps.count:
        raise NotStreamable(f'no message on {STATE}')
    steps = _details(_first(_decoded(raw_events), 'started', 'plant')).get('steps')
    return gaps.coverage(None if steps is None else int(steps))
