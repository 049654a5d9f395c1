"""
A recorded run loaded from its bag: states and events decoded into a :class:`RunRecord`.

A bag is read without ROS (:mod:`suspension_msgs_py.bag`, no rclpy anywhere here): the
``/suspension/state`` topic (sensor_msgs/JointState, ``name`` = the channels of
:data:`~suspension_sim.plant.SAMPLE_CHANNELS`, ``position`` = their values) and the
``/suspension/events`` topic (diagnostic_msgs/DiagnosticArray). The states are decoded
vectorised over the whole topic (:class:`~suspension_msgs_py.cdr.StateDecoder`) from the
payload blocks :meth:`~suspension_msgs_py.bag.BagReader.read_topics` gathers through the
chunks' message indexes. Scoring the run is :mod:`suspension_sim.evaluation.bag_scores`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from suspension_msgs_py import topics
from suspension_msgs_py.bag import BagError, BagReader
from suspension_msgs_py.cdr import decode_events, StateDecoder
from suspension_msgs_py.config import config_dir, ConfigError
from suspension_msgs_py.timebase import NS_PER_S, seconds_to_ns
from suspension_sim.evaluation.coverage import coverage
from suspension_sim.evaluation.record import REQUIRED_CHANNELS, RunRecord
from suspension_sim.evaluation.run_config import read_run_config, RunConfig
from suspension_sim.params import load_plant, MassSchedule
from suspension_sim.scenario import load_scenario, Scenario

#: The scenario of a run whose bag has no ``started`` event of the plant.
UNKNOWN_SCENARIO = '?'


class AnalysisError(BagError):
    """A bag cannot be scored; the message is one line naming the bag."""


def describe_mass(t, mass) -> str:
    """
    Return the sprung-mass schedule that sampled ``mass`` (kg) at ``t`` (s), as text.

    A constant, a single step or a linear ramp is described as
    :meth:`~suspension_sim.params.MassSchedule.describe` does (times on the sample grid);
    anything else as its range.
    """
    t = np.asarray(t, dtype=float)
    m = np.asarray(mass, dtype=float)
    if m.size == 0:
        return 'unknown'
    first, last = float(m[0]), float(m[-1])
    if np.all(m == first):
        return MassSchedule('constant', first, first).describe()
    changes = np.flatnonzero(np.diff(m) != 0.0)
    if changes.size == 1:
        return MassSchedule('step', first, last, float(t[changes[0] + 1])).describe()
    start, end = int(changes[0]), int(changes[-1]) + 1
    with np.errstate(all='ignore'):
        slope = np.diff(m[start:end + 1]) / np.diff(t[start:end + 1])
        ramp = bool(np.allclose(slope, slope[0], rtol=1e-6, atol=0.0))
    if ramp and np.all(m[:start + 1] == first) and np.all(m[end:] == last):
        return MassSchedule('ramp', first, last, float(t[start]), float(t[end])).describe()
    return f'{float(np.min(m)):g}..{float(np.max(m)):g} kg, varying'


def scenario_of(run: RunRecord) -> Scenario:
    """
    Return the scenario of a recorded run: the bag's own, else the configuration folder's.

    A bag with its run configuration (:mod:`~suspension_sim.evaluation.run_config`) gives
    the scenario file it ran; an older bag only names it, and it is loaded by that name.

    Raises
    ------
    AnalysisError
        If the bag names no scenario or the configuration has no valid one of that name.

    """
    config = run.meta.get('run_config')
    if config is not None:
        return config.scenario
    if run.scenario == UNKNOWN_SCENARIO:
        raise AnalysisError(f'{run.source}: no started event of the plant: the scenario (and '
                            f'so the scoring window) is unknown')
    try:
        return load_scenario(run.scenario)
    except ValueError as exc:
        raise AnalysisError(f'{run.source}: scenario of the run: {exc}') from None


def _first(events: list[dict], kind: str, node: str | None = None) -> dict | None:
    return next((e for e in events
                 if e['kind'] == kind and (node is None or e['node'] == node)), None)


#: The bag's names of the two topics a run is scored from (root names, whatever namespace
#: the car ran in: see the recorder).
STATE = topics.absolute(topics.STATE)
EVENTS = topics.absolute(topics.EVENTS)


def _details(event: dict | None) -> dict[str, str]:
    if event is None:
        return {}
    return {k: v for k, v in event.items() if k not in ('t', 'node', 'kind', 'level')}


def _open(path: Path, salvage: bool = False) -> BagReader:
    """Open the bag; refuse it unless it holds the state topic (both topics of their types)."""
    try:
        reader = BagReader(path, salvage=salvage)
    except BagError as exc:
        raise AnalysisError(str(exc)) from None
    types = reader.topics()
    if STATE not in types:
        raise AnalysisError(f'{path}: no {STATE} topic (topics: '
                            f'{", ".join(types) or "none"}): not a recorded plant run')
    for topic in (STATE, EVENTS):
        expected = topics.TOPIC_TYPES[topic.lstrip('/')]
        if topic in types and types[topic] != expected:
            raise AnalysisError(f'{path}: {topic} is {types[topic]}, expected {expected}')
    return reader


def _decode(path: Path, reader: BagReader,
            indexed: bool) -> tuple[StateDecoder, np.ndarray, dict[str, np.ndarray], list]:
    """Decode the bag: (decoder, state stamps in ns, channels, events in log-time order)."""
    decoder = StateDecoder()
    try:
        found = reader.read_topics([STATE, EVENTS], rows=[STATE],
                                   indexed=indexed)
        for rows in found[STATE].rows:
            decoder.add_rows(rows)
        decoder.add_messages([m.data for m in found[STATE].messages])
        t_ns, channels = decoder.result()
        events = [e for m in found[EVENTS].messages for e in decode_events(m.data)]
    except BagError as exc:         # damage found in a chunk read: its own one line
        raise AnalysisError(str(exc)) from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise AnalysisError(f'{path}: {STATE} or {EVENTS}: {exc}') from None
    if t_ns.size == 0:
        raise AnalysisError(f'{path}: no message on {STATE}')
    missing = [name for name in REQUIRED_CHANNELS if name not in channels]
    if missing:
        raise AnalysisError(f'{path}: {STATE} lacks the channels {", ".join(missing)} '
                            f'(has {", ".join(channels)}): a foreign state layout')
    return decoder, t_ns, channels, events


def _one_per_stamp(path: Path, t_ns: np.ndarray, channels: dict[str, np.ndarray]
                   ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Return the states in stamp order, each stamp once."""
    if t_ns.size < 2 or np.all(np.diff(t_ns) > 0):
        return t_ns, channels
    order = np.argsort(t_ns, kind='stable')
    t_ns = t_ns[order]
    channels = {name: values[order] for name, values in channels.items()}
    same = np.flatnonzero(np.diff(t_ns) == 0)
    # The plant re-offers sample 0 until the controller answers; the recorder keeps
    # every copy. An exact copy is the same sample; a different one is another run.
    values = np.column_stack([channels[name] for name in channels])
    if not np.array_equal(values[same], values[same + 1], equal_nan=True):
        raise AnalysisError(f'{path}: {same.size} state messages repeat the stamp of '
                            f'another with other values: not one run')
    keep = np.ones(t_ns.size, dtype=bool)
    keep[same + 1] = False
    return t_ns[keep], {name: values[keep] for name, values in channels.items()}


def _window(scenario: str | None, t: np.ndarray,
            config: RunConfig | None = None) -> tuple[float, float]:
    """Return the scenario's scoring window; the whole run when the scenario is unknown."""
    if config is not None:
        return config.scenario.score_start, config.scenario.score_end
    if scenario is not None:
        try:
            loaded = load_scenario(scenario)
            return loaded.score_start, loaded.score_end
        except ValueError:
            pass        # the record still loads; scoring it says why (scenario_of)
    return float(t[0]), float(t[-1])


def _controller_label(law: str | None, switches: list[dict]) -> str:
    """Return the law, with its switches (``'passive -> tdannc at 1.5 s'``); '?' if unknown."""
    text = law or '?'
    for switch in switches:
        text += f" -> {switch.get('to', '?')} at {switch['t']:g} s"
    return text


def load_run(path: str | os.PathLike, *, indexed: bool = True,
             salvage: bool = False) -> RunRecord:
    """
    Read and decode a recorded run.

    Parameters
    ----------
    path : path-like
        A bag directory (or one ``.mcap`` file) with ``/suspension/state``.
    indexed : bool
        Gather the states from the MCAP chunks through their message index (default);
        False reads every message through ``BagReader.messages`` (the same result).
    salvage : bool
        Read every intact chunk of a damaged bag instead of refusing it
        (``BagReader(..., salvage=True)``); ``meta['damage']`` lists what was skipped.

    Returns
    -------
    RunRecord
        ``source`` the bag's path; ``scenario`` the one the plant's ``started`` event names
        ('?' without one); ``controller`` the law with its switches; ``window`` the
        scenario's scoring window (the whole run when the scenario is unknown); ``meta``:
        ``path`` (Path), ``law`` (the law the controller node ran first, None for a bag
        without its ``controller_active`` event), ``controller_gains`` (``<law>.<gain>`` ->
        text), ``switches`` (``controller_switch`` events: ``from``, ``to``, ``t`` in s),
        ``t_ns`` (the stamps, int64), ``topic_counts`` (messages per topic), ``started`` and
        ``finished`` (the plant's events, as dicts or None), ``run_config`` (the
    :class:`~suspension_sim.evaluation.run_config.RunConfig` the bag carries, None for an
    older bag: its scenario window and plant come from it), ``vectorised`` and ``parsed``
        (states decoded through the array view and one by one), ``coverage`` (a
        :class:`~suspension_sim.evaluation.coverage.Coverage`: samples expected from the
        ``started`` event against those present, gaps, time covered); ``counts`` has
        ``expected_samples``, ``missing_samples`` and ``gaps`` from it.

    Raises
    ------
    AnalysisError
        One line naming the bag: not a bag, truncated (run ``suspension bag repair``),
        no ``/suspension/state`` or no message on it, a foreign state layout or type, or
        repeated stamps. (A :class:`~suspension_msgs_py.bag.BagError`.)

    """
    path = Path(path)
    reader = _open(path, salvage)
    config = bag_run_config(path, reader)
    decoder, t_ns, channels, events = _decode(path, reader, indexed)
    t_ns, channels = _one_per_stamp(path, t_ns, channels)
    started = _first(events, 'started', 'plant')
    gains = _details(_first(events, 'controller_active'))
    law = gains.pop('controller', None)
    switches = [{'t': e['t'], **_details(e)} for e in events if e['kind'] == 'controller_switch']
    finished = _first(events, 'finished', 'plant')
    scenario = _details(started).get('scenario')
    t = t_ns / NS_PER_S
    steps = _details(started).get('steps')
    plant = config.plant if config is not None else load_plant()
    covered = coverage(t_ns, seconds_to_ns(plant.step), None if steps is None else int(steps))
    return RunRecord(
        scenario=UNKNOWN_SCENARIO if scenario is None else scenario,
        controller=_controller_label(law, switches),
        mass=describe_mass(t, channels['sprung_mass']), t=t, channels=channels,
        window=_window(scenario, t, config), source=str(path), events=events,
        counts={'expected_samples': covered.expected, 'missing_samples': covered.missing,
                'gaps': covered.gaps},
        meta={'coverage': covered, 'path': path, 'law': law, 'controller_gains': gains,
              'switches': switches,
              't_ns': t_ns, 'topic_counts': reader.counts(), 'started': started,
              'finished': None if finished is None else _details(finished),
              'vectorised': decoder.vectorised, 'parsed': decoder.parsed,
              'damage': reader.damage, 'run_config': config})


def bag_run_config(path: str | os.PathLike, reader: BagReader) -> RunConfig | None:
    """Return the run configuration the bag carries (None: an older bag); AnalysisError."""
    try:
        return read_run_config(reader.files, path)
    except ConfigError as exc:
        raise AnalysisError(str(exc)) from None


#: Why a bag may carry no run configuration: said without guessing which.
NO_RUN_CONFIG_WHY = 'an older bag, or a recorder started without run_config'


def config_note(run: RunRecord) -> str | None:
    """
    Say where an older bag's configuration came from (None for a bag carrying its own).

    A bag without its configuration (recorded before bags carried one, or by a recorder
    started by hand without ``run_config``) is scored with the scenario and ``plant.yaml``
    of today's configuration folder, which may differ from those it ran.
    """
    if run.meta.get('run_config') is not None:
        return None
    return (f'{run.source}: the bag carries no run configuration ({NO_RUN_CONFIG_WHY}): '
            f'scenario {run.scenario!r} and plant.yaml taken from {config_dir()}')
