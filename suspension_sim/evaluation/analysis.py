"""Scores of recorded runs: read bags, decode the plant's states vectorised, score them.

``suspension score BAG...`` is this module on the command line. A bag is read without ROS
(:mod:`suspension_msgs_py.bag`, no rclpy anywhere here): the ``/suspension/state`` topic
(sensor_msgs/JointState, ``name`` = the channels of
:data:`~suspension_sim.plant.SAMPLE_CHANNELS`, ``position`` = their values) and the
``/suspension/events`` topic (diagnostic_msgs/DiagnosticArray). Every score of SPEC
section 4 is then computed per run (:func:`score_run`) and, among several bags, the
performance gains of eq. 11 against the passive run of the same scenario, road and mass
schedule (:func:`score_bags`).

Decoding is vectorised over a whole topic, not done message by message. The plant publishes
every state with the same layout (same frame, same channel names, one value per channel),
so the CDR bytes of all states differ only in the stamp and the values. The first message
is parsed with a small CDR reader to find where those are; every message is checked to
have the same length and the same bytes everywhere else (alignment padding aside); then
the stamps and values of all messages are read at once from one array of shape
``(messages, length)``. Messages that do
not share the first one's layout are parsed one by one (and must still carry the same
channel names). Where the bag is an indexed MCAP file (what the recorder writes), the state
records are also gathered from each decompressed chunk through its message index, with
array indexing, instead of through the MCAP library's per-message reader.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from suspension_msgs_py.bag import BagError, BagReader, NS_PER_S
from suspension_sim.params import MassSchedule, PlantParams, load_plant
from suspension_sim.scenario import Scenario, load_scenario
from suspension_sim.evaluation.scores import (BASIC_SCORES, EXTRA_OBJECTIVES, SCORES, acceleration_spectrum,
                                   full_scores, performance_gains, sampling_rate, window_mask)
from suspension_msgs_py import topics

#: Topic names and types read here (as in ``suspension_msgs_py.topics``, which needs rclpy).
STATE_TOPIC = '/suspension/state'
EVENTS_TOPIC = '/suspension/events'
STATE_TYPE = 'sensor_msgs/msg/JointState'
EVENTS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'

#: The state channels the scores need.
REQUIRED_CHANNELS = ('body_acceleration', 'deflection', 'tire_load', 'road_height',
                     'sprung_mass')

#: diagnostic_msgs/DiagnosticStatus levels by value, named as ``topics.LEVELS`` names them.
LEVEL_NAMES = topics.LEVEL_NAMES

#: The upper end of the spectrum (Hz), as in the paper's Figs. 9-10.
SPECTRUM_MAX_HZ = 10.0

_ENCAPSULATIONS = {b'\x00\x01': '<', b'\x00\x00': '>'}     # plain CDR, little / big endian
_CDR_HEADER = 4
_STAMP_END = _CDR_HEADER + 8                                 # int32 sec + uint32 nanosec
_ROWS_PER_CHECK = 1 << 16        # rows compared at once in the layout check (memory bound)

# MCAP records inside a chunk (https://mcap.dev/spec): opcode, record length, then for a
# Message channel id (u16), sequence (u32), log time and publish time (u64): 22 bytes.
_OPCODE_MESSAGE = 0x05
_OPCODE_CHUNK = 0x06
_OPCODE_MESSAGE_INDEX = 0x07
_RECORD_HEAD = 9
_MESSAGE_HEAD = 22


class AnalysisError(BagError):
    """A bag cannot be scored; the message is one line naming the bag."""


# -- CDR ----------------------------------------------------------------------------------
class _Cdr:
    """A minimal reader of plain CDR (XCDR1) as rmw serializes ROS 2 messages.

    Alignment is relative to the end of the 4-byte encapsulation header; primitives align
    to their size, strings and sequences to their uint32 length.
    """

    def __init__(self, data: bytes) -> None:
        if len(data) < _CDR_HEADER:
            raise ValueError(f'CDR message of {len(data)} bytes has no encapsulation header')
        order = _ENCAPSULATIONS.get(bytes(data[:2]))
        if order is None:
            raise ValueError(f'CDR encapsulation 0x{bytes(data[:2]).hex()} is not plain CDR '
                             f'(0x0000 or 0x0001)')
        self.data = data
        self.order = order
        self.pos = _CDR_HEADER
        self.padding: list[tuple[int, int]] = []     # alignment gaps: any bytes may be there

    def align(self, size: int) -> None:
        gap = -(self.pos - _CDR_HEADER) % size
        if gap:
            self.padding.append((self.pos, self.pos + gap))
            self.pos += gap

    def _take(self, code: str, size: int):
        self.align(size)
        if self.pos + size > len(self.data):
            raise ValueError(f'CDR message of {len(self.data)} bytes ends inside a field at '
                             f'byte {self.pos}')
        (value,) = struct.unpack_from(self.order + code, self.data, self.pos)
        self.pos += size
        return value

    def uint8(self) -> int:
        return self._take('B', 1)

    def int32(self) -> int:
        return self._take('i', 4)

    def uint32(self) -> int:
        return self._take('I', 4)

    def string(self) -> str:
        size = self.uint32()
        end = self.pos + size
        if end > len(self.data):
            raise ValueError(f'CDR string of {size} bytes runs past the end of the message')
        raw = bytes(self.data[self.pos:end])
        self.pos = end
        return raw[:-1].decode('utf-8') if raw.endswith(b'\x00') else raw.decode('utf-8')

    def strings(self) -> list[str]:
        return [self.string() for _ in range(self.uint32())]

    def float64s(self) -> tuple[int, int]:
        """A float64 sequence: ``(offset of its first element, count)``; skipped over."""
        count = self.uint32()
        if count:
            self.align(8)
        start = self.pos
        self.pos += 8 * count
        if self.pos > len(self.data):
            raise ValueError(f'CDR sequence of {count} float64 runs past the end of the '
                             f'message')
        return start, count

    def values(self, start: int, count: int) -> np.ndarray:
        return np.frombuffer(self.data, self.order + 'f8', count, start).astype(np.float64)

    def stamp_ns(self) -> int:
        sec = self.int32()
        return sec * NS_PER_S + self.uint32()


@dataclass(frozen=True)
class JointStateFields:
    """One JointState as parsed from CDR: stamp (ns), frame, names, where the values are."""

    stamp_ns: int
    frame_id: str
    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    position_offset: int        # byte offset of position[0] in the message
    length: int                 # bytes the message's fields take (padding after excluded)
    order: str                  # '<' little endian, '>' big endian
    padding: tuple[tuple[int, int], ...] = ()     # alignment gaps (start, end) before that


def parse_joint_state(data: bytes) -> JointStateFields:
    """Parse one CDR-serialized sensor_msgs/JointState.

    Raises
    ------
    ValueError
        If ``data`` is not plain CDR or ends inside a field.
    """
    cdr = _Cdr(data)
    stamp = cdr.stamp_ns()
    frame = cdr.string()
    names = tuple(cdr.strings())
    sequences = [cdr.float64s() for _ in range(3)]
    values = [cdr.values(start, count) for start, count in sequences]
    return JointStateFields(stamp, frame, names, *values, sequences[0][0], cdr.pos, cdr.order,
                            tuple(cdr.padding))


def decode_events(data: bytes) -> list[dict]:
    """The events of one CDR-serialized diagnostic_msgs/DiagnosticArray.

    Returns
    -------
    list of dict
        One per status, as ``suspension_msgs_py.ros.convert.event_from_msg`` gives them:
        ``{'t': stamp (s), 'node': name, 'kind': message, 'level': 'ok' | 'warn' | 'error'
        (else the level byte as text), **values}``, the values as strings.

    Raises
    ------
    ValueError
        If ``data`` is not plain CDR or ends inside a field.
    """
    cdr = _Cdr(data)
    t = cdr.stamp_ns() / NS_PER_S
    cdr.string()                                    # frame_id
    events = []
    for _ in range(cdr.uint32()):
        level = cdr.uint8()
        node, kind = cdr.string(), cdr.string()
        cdr.string()                                # hardware_id
        details = {}
        for _ in range(cdr.uint32()):
            key = cdr.string()
            details[key] = cdr.string()
        events.append({'t': t, 'node': node, 'kind': kind,
                       'level': LEVEL_NAMES.get(level, str(bytes([level]))), **details})
    return events


class _StateDecoder:
    """Decodes JointState states in blocks, vectorised where they share one layout.

    The layout is the first message's: a message has it when it has the same length and
    the same bytes outside the stamp and the position values (encapsulation, frame, names,
    the position count, the empty velocity and effort). Alignment padding and bytes after
    the last field are not compared: serializers need not initialise them. Messages
    without the layout are parsed one at a time and must have the same channel names.
    """

    def __init__(self) -> None:
        self.names: tuple[str, ...] | None = None
        self._stamps: list[np.ndarray] = []
        self._values: list[np.ndarray] = []
        self._positions: list[np.ndarray] = []     # where each decoded message came
        self._count = 0
        self._dtype: np.dtype | None = None
        self._fixed: list[tuple[str, np.void]] = []
        self.vectorised = 0         # messages decoded through the array view
        self.parsed = 0             # messages parsed one by one

    def _set_layout(self, first: bytes) -> None:
        fields = parse_joint_state(first)
        if len(fields.position) != len(fields.names):
            raise ValueError(f'state message has {len(fields.names)} channel names and '
                             f'{len(fields.position)} position values')
        self.names = fields.names
        length, start = len(first), fields.position_offset
        end = start + 8 * len(fields.names)
        order = fields.order
        formats = {'sec': (order + 'i4', 4), 'nanosec': (order + 'u4', 8),
                   'values': ((order + 'f8', (len(fields.names),)), start)}
        # The bytes every message must share: all but the stamp, the values, the padding.
        skipped = sorted([(_CDR_HEADER, _STAMP_END), (start, end), (fields.length, length),
                          *fields.padding])
        lo = 0
        for gap_start, gap_end in skipped + [(length, length)]:
            if gap_start > lo:
                name = f'fixed{len(self._fixed)}'
                formats[name] = (f'V{gap_start - lo}', lo)
                self._fixed.append((name, np.void(bytes(first[lo:gap_start]))))
            lo = max(lo, gap_end)
        self._dtype = np.dtype({'names': list(formats),
                                'formats': [f for f, _ in formats.values()],
                                'offsets': [o for _, o in formats.values()],
                                'itemsize': length})

    def _take(self, count: int, positions: np.ndarray | None) -> np.ndarray:
        if positions is None:
            positions = np.arange(self._count, self._count + count)
        self._count += count
        return positions

    def add_rows(self, rows: np.ndarray, positions: np.ndarray | None = None) -> None:
        """Add equal-length messages given as a C-contiguous uint8 array (messages, bytes).

        ``positions`` says where each message stands among all those added (default: after
        the ones added so far); :meth:`result` returns the messages in that order.
        """
        positions = self._take(rows.shape[0], positions)
        if rows.shape[0] == 0:
            return
        if self._dtype is None:
            self._set_layout(rows[0].tobytes())
        if rows.shape[1] != self._dtype.itemsize:
            self._parse([row.tobytes() for row in rows], positions)
            return
        records = rows.reshape(-1).view(self._dtype)
        same = self._same_layout(records)
        if not same.all():
            others = np.flatnonzero(~same)
            self._parse([rows[i].tobytes() for i in others.tolist()], positions[others])
            records, positions = records[same], positions[same]
        self._stamps.append(records['sec'].astype(np.int64) * NS_PER_S
                            + records['nanosec'].astype(np.int64))
        self._values.append(records['values'].astype(np.float64))
        self._positions.append(positions)
        self.vectorised += records.size

    def _same_layout(self, records: np.ndarray) -> np.ndarray:
        """Which messages have the layout (bool per message)."""
        same = np.ones(records.size, dtype=bool)
        for start in range(0, records.size, _ROWS_PER_CHECK):
            block = records[start:start + _ROWS_PER_CHECK]
            for name, value in self._fixed:
                same[start:start + block.size] &= block[name] == value
        return same

    def add_messages(self, datas: Sequence[bytes]) -> None:
        """Add messages given as bytes; those of the layout's length are vectorised."""
        positions = self._take(len(datas), None)
        if not datas:
            return
        if self._dtype is None:
            self._set_layout(datas[0])
        length = self._dtype.itemsize
        sizes = np.fromiter((len(d) for d in datas), np.int64, len(datas))
        fitting = sizes == length
        if fitting.all():
            rows = np.frombuffer(b''.join(datas), np.uint8).reshape(len(datas), length)
            self.add_rows(rows, positions)
            return
        chosen = np.flatnonzero(fitting).tolist()
        if chosen:
            rows = np.frombuffer(b''.join(datas[i] for i in chosen), np.uint8)
            self.add_rows(rows.reshape(len(chosen), length), positions[chosen])
        others = np.flatnonzero(~fitting).tolist()
        self._parse([datas[i] for i in others], positions[others])

    def _parse(self, datas: Sequence[bytes], positions: np.ndarray) -> None:
        """Messages parsed one by one; each must name the layout's channels."""
        if not datas:
            return
        stamps = np.empty(len(datas), np.int64)
        values = np.empty((len(datas), len(self.names)))
        for i, data in enumerate(datas):
            fields = parse_joint_state(data)
            if fields.names != self.names or len(fields.position) != len(self.names):
                raise ValueError(f'the state message stamped {fields.stamp_ns / NS_PER_S:.9g} '
                                 f's has channels {list(fields.names)!r} with '
                                 f'{len(fields.position)} values, the first has '
                                 f'{list(self.names)!r}')
            stamps[i] = fields.stamp_ns
            values[i] = fields.position
        self._stamps.append(stamps)
        self._values.append(values)
        self._positions.append(np.asarray(positions))
        self.parsed += len(datas)

    def result(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(stamps in ns, channel -> values) of every message added, in their order."""
        if self.names is None or not self._stamps:
            return np.empty(0, np.int64), {}
        stamps = np.concatenate(self._stamps)
        values = np.concatenate(self._values)
        positions = np.concatenate(self._positions)
        if positions.size > 1 and not np.all(np.diff(positions) > 0):
            order = np.argsort(positions, kind='stable')
            stamps, values = stamps[order], values[order]
        return stamps, {name: np.ascontiguousarray(values[:, i])
                        for i, name in enumerate(self.names)}


def decode_states(datas: Sequence[bytes]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Decode many CDR-serialized JointState state messages at once.

    Parameters
    ----------
    datas : sequence of bytes
        The messages' CDR bytes, as recorded (plain CDR, either byte order).

    Returns
    -------
    t_ns : numpy.ndarray of int64
        Header stamps in nanoseconds, in message order.
    channels : dict of str to numpy.ndarray of float64
        Channel name (``name[i]``) -> the ``position[i]`` of every message, in SI units.

    Messages sharing the first one's layout (length and every byte outside the stamp, the
    values and the alignment padding) are decoded with one array view of all of them; the
    others are parsed one by one. The result equals rclpy's deserialization exactly.

    Raises
    ------
    ValueError
        If a message is not plain CDR, is cut, has a value count that differs from its name
        count, or names other channels than the first message.
    """
    decoder = _StateDecoder()
    decoder.add_messages(list(datas))
    return decoder.result()


# -- reading a bag ------------------------------------------------------------------------
@dataclass
class _Indexed:
    """One topic's messages gathered from an MCAP file's chunks through the message index."""

    rows: list[np.ndarray] = field(default_factory=list)        # blocks of one length
    messages: list[tuple[int, int, bytes]] = field(default_factory=list)  # (log, order, data)


def _decompress(compression: str, data: bytes, size: int) -> bytes | None:
    if compression == '':
        return data
    try:
        if compression == 'zstd':
            import zstandard
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        if compression == 'lz4':
            import lz4.frame
            return lz4.frame.decompress(data)
    except Exception:   # noqa: BLE001 - no library or a bad chunk: read the slow way
        return None
    return None


def _read_indexed(mcap_path: Path, topics: dict[str, bool]) -> dict[str, _Indexed] | None:
    """The messages of ``topics`` (name -> gather as rows) from an indexed MCAP file.

    For each chunk holding one of the topics, the chunk is decompressed once and the
    topic's message records are located through the chunk's message index. Rows: the
    payloads of each length in a chunk become one uint8 array (messages, bytes), gathered
    with one indexing operation; otherwise (log time, order, bytes) per message. None when
    the file does not allow it (no summary, no chunk index, messages outside chunks, an
    unknown compression): the caller then reads the messages through
    :class:`~suspension_msgs_py.bag.BagReader`.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    try:
        with open(mcap_path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
            if summary is None or summary.statistics is None or not summary.chunk_indexes:
                return None
            wanted = {cid: channel.topic for cid, channel in summary.channels.items()
                      if channel.topic in topics}
            found = {topic: _Indexed() for topic in topics}
            indexed = {cid: 0 for cid in wanted}
            order = 0
            for chunk_index in summary.chunk_indexes:
                cids = [cid for cid in wanted if cid in chunk_index.message_index_offsets]
                if not cids:
                    continue
                records = _chunk_records(stream, chunk_index)
                if records is None:
                    return None
                stream.seek(chunk_index.chunk_start_offset + chunk_index.chunk_length)
                index_bytes = stream.read(chunk_index.message_index_length)
                for cid in cids:
                    position = (chunk_index.message_index_offsets[cid]
                                - chunk_index.chunk_start_offset - chunk_index.chunk_length)
                    entries = _message_index(index_bytes, position, cid)
                    if entries is None:
                        return None
                    indexed[cid] += len(entries)
                    topic = wanted[cid]
                    if not _gather(records, entries, cid, topics[topic], found[topic],
                                   order):
                        return None
                    order += len(entries)
    except (OSError, McapError, ValueError, struct.error):
        return None
    counts = summary.statistics.channel_message_counts
    if any(indexed[cid] != counts.get(cid, 0) for cid in wanted):
        return None         # some messages are not in indexed chunks
    return found


def _chunk_records(stream, chunk_index) -> np.ndarray | None:
    """The decompressed records of the chunk ``chunk_index`` points to, as uint8."""
    stream.seek(chunk_index.chunk_start_offset)
    raw = stream.read(chunk_index.chunk_length)
    if len(raw) != chunk_index.chunk_length or raw[0] != _OPCODE_CHUNK:
        return None
    position = _RECORD_HEAD + 8 + 8                     # start and end times
    uncompressed_size, _crc, name_length = struct.unpack_from('<QII', raw, position)
    position += 16
    compression = raw[position:position + name_length].decode('utf-8')
    position += name_length
    (size,) = struct.unpack_from('<Q', raw, position)
    position += 8
    data = _decompress(compression, raw[position:position + size], uncompressed_size)
    if data is None or len(data) != uncompressed_size:
        return None
    return np.frombuffer(data, np.uint8)


def _message_index(index_bytes: bytes, position: int, cid: int) -> np.ndarray | None:
    """(log_time, offset) pairs of a MessageIndex record, as an (n, 2) uint64 array."""
    if position < 0 or index_bytes[position] != _OPCODE_MESSAGE_INDEX:
        return None
    channel, size = struct.unpack_from('<HI', index_bytes, position + _RECORD_HEAD)
    if channel != cid or size % 16:
        return None
    start = position + _RECORD_HEAD + 6
    return np.frombuffer(index_bytes, '<u8', size // 8, start).reshape(-1, 2)


def _gather(records: np.ndarray, entries: np.ndarray, cid: int, as_rows: bool,
            into: _Indexed, order: int) -> bool:
    """Append the payloads of the Message records at ``entries``' offsets to ``into``."""
    offsets = entries[:, 1].astype(np.int64)
    if offsets.size == 0:
        return True
    if offsets.max() + _RECORD_HEAD + _MESSAGE_HEAD > records.size:
        return False
    if not np.all(records[offsets] == _OPCODE_MESSAGE):
        return False
    lengths = sliding_window_view(records, 8)[offsets + 1].copy().view('<u8').ravel()
    channels = sliding_window_view(records, 2)[offsets + _RECORD_HEAD].copy().view('<u2')
    if not np.all(channels == cid) or np.any(lengths < _MESSAGE_HEAD):
        return False
    starts = offsets + _RECORD_HEAD + _MESSAGE_HEAD
    sizes = (lengths - _MESSAGE_HEAD).astype(np.int64)
    if np.any(starts + sizes > records.size):
        return False
    one_by_one = range(offsets.size)
    if as_rows:
        # One block per payload length: one indexing operation each.
        for size in np.unique(sizes[sizes > 0]).tolist():
            into.rows.append(sliding_window_view(records, size)[starts[sizes == size]])
        one_by_one = np.flatnonzero(sizes == 0).tolist()
    for i in one_by_one:
        start, size = int(starts[i]), int(sizes[i])
        into.messages.append((int(entries[i, 0]), order + i,
                              records[start:start + size].tobytes()))
    return True


def _read_topics(reader: BagReader, indexed: bool) -> tuple[_StateDecoder, list[bytes]]:
    """The decoded states and the events' CDR bytes (in log-time order) of a bag."""
    decoder = _StateDecoder()
    wanted = {STATE_TOPIC: True, EVENTS_TOPIC: False}
    gathered = None
    if indexed:
        gathered = [_read_indexed(path, wanted) for path in reader.files]
        if any(g is None for g in gathered):
            gathered = None
    if gathered is None:
        states, events = [], []
        for message in reader.messages(list(wanted)):
            (states if message.topic == STATE_TOPIC else events).append(message.data)
        decoder.add_messages(states)
        return decoder, events
    timed = []
    for number, found in enumerate(gathered):
        for rows in found[STATE_TOPIC].rows:
            decoder.add_rows(rows)
        leftover = sorted(found[STATE_TOPIC].messages)
        decoder.add_messages([data for _, _, data in leftover])
        timed += [(log, number, order, data)
                  for log, order, data in found[EVENTS_TOPIC].messages]
    return decoder, [data for *_, data in sorted(timed)]


# -- runs ---------------------------------------------------------------------------------
@dataclass
class RunData:
    """One recorded run, decoded.

    Attributes
    ----------
    path : Path
        The bag.
    scenario : str or None
        The scenario name of the plant's ``started`` event (None without one).
    controller : str or None
        The law the controller node ran first (its ``controller_active`` event; None for a
        bag recorded before that event existed).
    controller_gains : dict of str to str
        The gains of that event, ``<law>.<gain>`` -> value as text.
    switches : list of dict
        The ``controller_switch`` events (``from``, ``to``, ``t`` in s), in order.
    mass : str
        The sprung-mass schedule, told by the ``sprung_mass`` channel (as
        ``MassSchedule.describe`` writes it).
    t_ns : numpy.ndarray of int64
        State stamps in ns, increasing.
    t : numpy.ndarray
        The same in s.
    channels : dict of str to numpy.ndarray
        State channel -> values at ``t`` (SI units; ``sprung_mass`` in kg).
    events : list of dict
        Every event of the bag, in log-time order (``decode_events`` dicts).
    counts : dict of str to int
        Messages per topic in the bag.
    started, finished : dict or None
        The plant's ``started`` and ``finished`` events (``finished`` carries its counts).
    """

    path: Path
    scenario: str | None
    controller: str | None
    controller_gains: dict[str, str]
    switches: list[dict]
    mass: str
    t_ns: np.ndarray
    t: np.ndarray
    channels: dict[str, np.ndarray]
    events: list[dict]
    counts: dict[str, int]
    started: dict | None
    finished: dict | None
    vectorised: int = 0         # states decoded through the array view
    parsed: int = 0             # states parsed one by one

    @property
    def sprung_mass(self) -> np.ndarray:
        """m_c at ``t`` (kg)."""
        return self.channels['sprung_mass']

    @property
    def controller_text(self) -> str:
        """The law, with its switches (``'passive -> tdannc at 1.5 s'``); '?' if unknown."""
        text = self.controller or '?'
        for switch in self.switches:
            text += f" -> {switch.get('to', '?')} at {switch['t']:g} s"
        return text


def describe_mass(t, mass) -> str:
    """The sprung-mass schedule that sampled ``mass`` (kg) at ``t`` (s), as text.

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


def _first(events: list[dict], kind: str, node: str | None = None) -> dict | None:
    return next((e for e in events
                 if e['kind'] == kind and (node is None or e['node'] == node)), None)


def _details(event: dict | None) -> dict[str, str]:
    if event is None:
        return {}
    return {k: v for k, v in event.items() if k not in ('t', 'node', 'kind', 'level')}


def load_run(path: str | os.PathLike, *, indexed: bool = True) -> RunData:
    """Read and decode a recorded run.

    Parameters
    ----------
    path : path-like
        A bag directory (or one ``.mcap`` file) with ``/suspension/state``.
    indexed : bool
        Gather the states from the MCAP chunks through their message index (default);
        False reads every message through ``BagReader.messages`` (the same result).

    Raises
    ------
    AnalysisError
        One line naming the bag: not a bag, truncated (run ``suspension bag repair``),
        no ``/suspension/state`` or no message on it, a foreign state layout or type, or
        repeated stamps. (A :class:`~suspension_msgs_py.bag.BagError`.)
    """
    path = Path(path)
    try:
        reader = BagReader(path)
    except BagError as exc:
        raise AnalysisError(str(exc)) from None
    types = reader.topics()
    if STATE_TOPIC not in types:
        raise AnalysisError(f'{path}: no {STATE_TOPIC} topic (topics: '
                            f'{", ".join(types) or "none"}): not a recorded plant run')
    for topic, expected in ((STATE_TOPIC, STATE_TYPE), (EVENTS_TOPIC, EVENTS_TYPE)):
        if topic in types and types[topic] != expected:
            raise AnalysisError(f'{path}: {topic} is {types[topic]}, expected {expected}')
    try:
        decoder, event_datas = _read_topics(reader, indexed)
        t_ns, channels = decoder.result()
        events = [e for data in event_datas for e in decode_events(data)]
    except (ValueError, UnicodeDecodeError) as exc:
        raise AnalysisError(f'{path}: {STATE_TOPIC} or {EVENTS_TOPIC}: {exc}') from None
    if t_ns.size == 0:
        raise AnalysisError(f'{path}: no message on {STATE_TOPIC}')
    missing = [name for name in REQUIRED_CHANNELS if name not in channels]
    if missing:
        raise AnalysisError(f'{path}: {STATE_TOPIC} lacks the channels {", ".join(missing)} '
                            f'(has {", ".join(channels)}): a foreign state layout')
    if t_ns.size > 1 and not np.all(np.diff(t_ns) > 0):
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
        t_ns = t_ns[keep]
        channels = {name: values[keep] for name, values in channels.items()}
    started = _first(events, 'started', 'plant')
    active = _first(events, 'controller_active')
    gains = _details(active)
    controller = gains.pop('controller', None)
    switches = [{'t': e['t'], **_details(e)} for e in events if e['kind'] == 'controller_switch']
    finished = _first(events, 'finished', 'plant')
    t = t_ns / NS_PER_S
    return RunData(path, _details(started).get('scenario'), controller, gains, switches,
                   describe_mass(t, channels['sprung_mass']), t_ns, t, channels, events,
                   reader.counts(), started, None if finished is None else _details(finished),
                   decoder.vectorised, decoder.parsed)


def _scenario_of(run: RunData, scenario: Scenario | None,
                 directory: str | os.PathLike | None = None) -> Scenario:
    if scenario is not None:
        return scenario
    if run.scenario is None:
        raise AnalysisError(f'{run.path}: no started event of the plant: the scenario (and '
                            f'so the scoring window) is unknown')
    try:
        return load_scenario(run.scenario, directory)
    except ValueError as exc:
        raise AnalysisError(f'{run.path}: scenario of the run: {exc}') from None


def score_run(run: RunData, plant: PlantParams | None = None,
              scenario: Scenario | None = None) -> dict[str, Any]:
    """Every score of SPEC section 4 of one run, over its scenario's scoring window.

    Parameters
    ----------
    run : RunData
        The run (:func:`load_run`).
    plant : PlantParams, optional
        Gives the travel limit and the static wheel load; default ``plant.yaml``.
    scenario : Scenario, optional
        Gives the scoring window; default the scenario named by the run's ``started`` event,
        loaded from the configuration.

    Returns
    -------
    dict
        ``scores``: :func:`~suspension_sim.evaluation.scores.full_scores` (the keys of
        :data:`~suspension_sim.evaluation.scores.SCORES`, SI units); ``fft``: ``frequency`` (Hz) and
        ``magnitude`` (m/s^2) arrays, the body acceleration's spectrum over 0-10 Hz
        (:func:`~suspension_sim.evaluation.scores.acceleration_spectrum` of the windowed samples);
        ``window`` (s, s); ``sampling_rate`` (Hz); ``samples`` scored; ``states`` in the
        bag; ``counts``: messages per topic.

    Raises
    ------
    AnalysisError
        If the scenario is unknown or the window holds no uniformly spaced samples.
    """
    plant = plant or load_plant()
    scenario = _scenario_of(run, scenario)
    window = (scenario.score_start, scenario.score_end)
    acc = run.channels['body_acceleration']
    try:
        scores = full_scores(run.t, acc, run.channels['deflection'],
                             run.channels['tire_load'], window, plant)
        mask = window_mask(run.t, window)
        fs = sampling_rate(run.t[mask])
        frequency, magnitude = acceleration_spectrum(acc[mask], fs, SPECTRUM_MAX_HZ)
    except ValueError as exc:
        raise AnalysisError(f'{run.path}: cannot score over {window[0]:g}..{window[1]:g} s: '
                            f'{exc}') from None
    return {'scores': scores, 'fft': {'frequency': frequency, 'magnitude': magnitude},
            'window': window, 'sampling_rate': fs, 'samples': int(mask.sum()),
            'states': int(run.t.size), 'counts': dict(run.counts)}


@dataclass
class RunScore:
    """The scores of one bag, and its gains against its passive partner.

    ``gains`` are eq. 11's ``1 - |obj| / |obj_passive|`` (unitless) for
    :data:`~suspension_sim.evaluation.scores.BASIC_SCORES` and ``acc_wk_rms``, against ``reference``
    (the passive run of the same scenario, road and mass schedule among the bags scored
    together); None for a passive run and for a run without such a partner. ``spectrum``
    is (frequencies in Hz, magnitudes in m/s^2) over 0-10 Hz.
    """

    path: Path
    scenario: str
    controller: str | None
    mass: str
    scores: dict[str, Any]
    gains: dict[str, float] | None
    spectrum: tuple[np.ndarray, np.ndarray]
    reference: Path | None = None
    window: tuple[float, float] = (0.0, 0.0)
    sampling_rate: float = math.nan
    samples: int = 0
    states: int = 0
    counts: dict[str, int] = field(default_factory=dict)
    finished: dict | None = None
    controller_text: str = '?'
    controller_gains: dict[str, str] = field(default_factory=dict)


def _is_passive(run: RunData) -> bool:
    return run.controller == 'passive' and not run.switches


def _same_road_and_mass(run: RunData, other: RunData, window: tuple[float, float]) -> bool:
    """Both runs saw the same road heights and sprung mass at the same stamps in the
    scoring window."""
    mine, theirs = window_mask(run.t, window), window_mask(other.t, window)
    if not np.array_equal(run.t_ns[mine], other.t_ns[theirs]):
        return False
    return all(np.array_equal(run.channels[name][mine], other.channels[name][theirs])
               for name in ('road_height', 'sprung_mass'))


def score_bags(paths: Iterable[str | os.PathLike], plant: PlantParams | None = None,
               *, indexed: bool = True) -> list[RunScore]:
    """Score every bag of ``paths``, with gains against a passive partner among them.

    A run's partner is a passive run (``controller_active`` says ``passive``, no switch)
    of the same scenario whose road height and sprung mass equal the run's, sample for
    sample, over the scoring window: the same road and the same mass schedule. The
    gains are :func:`~suspension_sim.evaluation.scores.performance_gains` of the two score sets.

    Raises
    ------
    AnalysisError
        On the first bag that cannot be read or scored (one line naming it).
    """
    plant = plant or load_plant()
    runs: list[tuple[RunData, Scenario, dict]] = []
    scenarios: dict[str, Scenario] = {}
    for path in paths:
        run = load_run(path, indexed=indexed)
        if run.scenario not in scenarios:
            scenarios[run.scenario] = _scenario_of(run, None)
        scenario = scenarios[run.scenario]
        runs.append((run, scenario, score_run(run, plant, scenario)))
    results = []
    for run, scenario, scored in runs:
        gains = reference = None
        if not _is_passive(run):
            for other, _, other_scored in runs:
                if (_is_passive(other) and other.scenario == run.scenario
                        and _same_road_and_mass(run, other, scored['window'])):
                    gains = performance_gains(scored['scores'], other_scored['scores'])
                    reference = other.path
                    break
        results.append(RunScore(
            run.path, scenario.name, run.controller, run.mass, scored['scores'], gains,
            (scored['fft']['frequency'], scored['fft']['magnitude']), reference,
            scored['window'], scored['sampling_rate'], scored['samples'], scored['states'],
            scored['counts'], run.finished, run.controller_text, run.controller_gains))
    return results


# -- reports ------------------------------------------------------------------------------
def _plain(value):
    """A JSON-ready copy: arrays to lists, non-finite floats to None, paths to text."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def run_document(run: RunScore) -> dict:
    """One run as a JSON-ready dict (spectrum arrays as lists; NaN as null)."""
    frequency, magnitude = run.spectrum
    return _plain({
        'path': run.path, 'scenario': run.scenario, 'controller': run.controller,
        'controller_run': run.controller_text, 'controller_gains': run.controller_gains,
        'mass': run.mass, 'score_window': list(run.window), 'sampling_rate': run.sampling_rate,
        'samples': run.samples, 'states': run.states, 'scores': run.scores,
        'gains': run.gains, 'gains_against': run.reference,
        'units': {name: SCORES[name][0] for name in run.scores if name in SCORES},
        'spectrum': {'frequency': frequency, 'magnitude': magnitude,
                     'units': ['Hz', 'm/s^2']},
        'counts': run.counts, 'finished': run.finished})


def scores_document(runs: Sequence[RunScore]) -> list[dict]:
    """The JSON document of ``suspension score --json``: one dict per run."""
    return [run_document(run) for run in runs]


def _format_value(value) -> str:
    if isinstance(value, (bool, np.bool_)):
        return 'yes' if value else 'NO'
    return f'{value:.5g}'


def format_run(run: RunScore) -> str:
    """The text table of one run: scores with units, constraint verdicts, gains."""
    lo, hi = run.window
    title = (f'{run.path}: {run.scenario} / {run.controller_text} (mass {run.mass}, scored '
             f'over {lo:g}..{hi:g} s, {run.samples} of {run.states} states at '
             f'{run.sampling_rate:.6g} Hz)')
    lines = [title, '-' * len(title)]
    gains = run.gains or {}
    lines.append(f'{"score":<22} {"value":>12} {"unit":<6} {"gain":>8}  description')
    for name, value in run.scores.items():
        unit, description = SCORES.get(name, ('', ''))
        gain = gains.get(name)
        gain_text = '' if gain is None else (
            'n/a' if not math.isfinite(gain) else f'{100 * gain:+.1f}%')
        lines.append(f'{name:<22} {_format_value(value):>12} {unit:<6} {gain_text:>8}  '
                     f'{description}')
    if run.reference is not None:
        lines.append(f'gain: eq. 11, 1 - |score| / |passive score|, against {run.reference}')
    elif run.controller == 'passive' and run.controller_text == 'passive':
        lines.append('gain: none (this is a passive run)')
    else:
        lines.append('gain: none (no passive run of the same scenario, road and mass '
                     'among the bags)')
    frequency, magnitude = run.spectrum
    if magnitude.size > 1:
        peak = int(np.argmax(magnitude[1:])) + 1
        lines.append(f'spectrum: {magnitude.size} bins over 0-{frequency[-1]:g} Hz '
                     f'(resolution {frequency[1]:.3g} Hz), largest {magnitude[peak]:.4g} '
                     f'm/s^2 at {frequency[peak]:.3g} Hz')
    done = run.finished
    if done is not None:
        shown = ', '.join(f'{k} {v}' for k, v in done.items() if k != 'loop_seconds')
        lines.append(f'plant: {shown}')
    else:
        lines.append('plant: no finished event (the run did not end normally)')
    return '\n'.join(lines)


def format_scores(runs: Sequence[RunScore]) -> str:
    """The text report of ``suspension score``: one table per run."""
    return '\n\n'.join(format_run(run) for run in runs)


#: Objectives with a gain column in ``scores.csv``.
GAIN_NAMES = BASIC_SCORES + EXTRA_OBJECTIVES


def scores_csv(runs: Sequence[RunScore]) -> str:
    """``scores.csv``: one row per run (scores, then ``gain_<score>``; empty without)."""
    names = list(SCORES)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator='\n')
    writer.writerow(['path', 'scenario', 'controller', 'mass', 'window_start', 'window_end',
                     'samples', *names, 'gains_against', *(f'gain_{n}' for n in GAIN_NAMES)])
    for run in runs:
        values = []
        for name in names:
            value = run.scores.get(name, '')
            values.append(str(bool(value)).lower() if isinstance(value, (bool, np.bool_))
                          else repr(float(value)) if value != '' else '')
        gains = run.gains or {}
        gain_values = ['' if gains.get(n) is None or not math.isfinite(gains[n])
                       else repr(float(gains[n])) for n in GAIN_NAMES]
        writer.writerow([str(run.path), run.scenario, run.controller_text, run.mass,
                         repr(run.window[0]), repr(run.window[1]), run.samples, *values,
                         '' if run.reference is None else str(run.reference), *gain_values])
    return buffer.getvalue()


def write_scores(runs: Sequence[RunScore], directory: str | os.PathLike) -> list[Path]:
    """Write ``scores.json`` (as ``--json`` prints) and ``scores.csv`` into ``directory``.

    Returns the two paths. Raises :class:`AnalysisError` when they cannot be written.
    """
    directory = Path(directory)
    targets = [directory / 'scores.json', directory / 'scores.csv']
    try:
        directory.mkdir(parents=True, exist_ok=True)
        targets[0].write_text(json.dumps(scores_document(runs), indent=2) + '\n',
                              encoding='utf-8')
        targets[1].write_text(scores_csv(runs), encoding='utf-8')
    except OSError as exc:
        raise AnalysisError(f'{directory}: cannot write the scores ({exc.strerror or exc})') \
            from None
    return targets


__all__ = ['AnalysisError', 'RunData', 'RunScore', 'decode_events', 'decode_states',
           'describe_mass', 'format_scores', 'load_run', 'parse_joint_state', 'score_bags',
           'score_run', 'scores_csv', 'scores_document', 'write_scores']
