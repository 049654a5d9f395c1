"""
Plain CDR (XCDR1) as rmw serializes the graph's messages, decoded without ROS.

One decoder for everything that reads CDR bytes outside rclpy: the stamp at the start of
any stamped message (:func:`cdr_stamp_ns`, the recorder's send time), a JointState
(:func:`parse_joint_state`), a DiagnosticArray of events (:func:`decode_events`) and many
``/suspension/state`` messages at once (:func:`decode_states`, :class:`StateDecoder`).

The states are decoded vectorised, not message by message. The plant publishes every state
with the same layout (same frame, same channel names, one value per channel), so the CDR
bytes of all states differ only in the stamp and the values. The first message is parsed
to find where those are; every message is checked to have the same length and the same
bytes everywhere else (alignment padding aside); then the stamps and values of all
messages are read at once from one array of shape ``(messages, length)``. Messages that do
not share the first one's layout are parsed one by one (and must still carry the same
channel names).
"""

from __future__ import annotations

from dataclasses import dataclass
import struct
from typing import Sequence

import numpy as np
from suspension_msgs_py.timebase import NS_PER_S
from suspension_msgs_py.topics import LEVEL_NAMES

_ENCAPSULATIONS = {b'\x00\x01': '<', b'\x00\x00': '>'}     # plain CDR, little / big endian
_CDR_HEADER = 4
_STAMP_END = _CDR_HEADER + 8                                 # int32 sec + uint32 nanosec
_ROWS_PER_CHECK = 1 << 16        # rows compared at once in the layout check (memory bound)


def cdr_stamp_ns(data: bytes) -> int:
    """
    Return the ``builtin_interfaces/Time`` at the start of a CDR message, in nanoseconds.

    Every stamped message (``std_msgs/Header`` first) and ``rosgraph_msgs/Clock`` start
    with that Time right after the 4-byte encapsulation header; byte 1 of the header says
    the byte order (1: little endian).

    Raises
    ------
    ValueError
        If ``data`` is too short to hold a stamp.

    """
    if len(data) < _STAMP_END:
        raise ValueError(f'CDR message of {len(data)} bytes has no stamp')
    order = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', data, _CDR_HEADER)
    return sec * NS_PER_S + nanosec


class _Cdr:
    """
    A minimal reader of plain CDR (XCDR1) as rmw serializes ROS 2 messages.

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
        """Return a float64 sequence: ``(offset of its first element, count)``; skipped over."""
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
    """
    Parse one CDR-serialized sensor_msgs/JointState.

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
    """
    Return the events of one CDR-serialized diagnostic_msgs/DiagnosticArray.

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


class StateDecoder:
    """
    Decodes JointState states in blocks, vectorised where they share one layout.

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
        self._template: np.ndarray | None = None   # the first message's bytes
        self._fixed_mask: np.ndarray | None = None  # 0xff where every message must agree
        self._tiled: tuple[np.ndarray, np.ndarray] | None = None   # both, over a block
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
        mask = np.full(length, 0xff, np.uint8)
        for gap_start, gap_end in skipped:
            mask[gap_start:gap_end] = 0
        self._template = np.frombuffer(first, np.uint8).copy()
        self._fixed_mask = mask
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
        """
        Add equal-length messages given as a C-contiguous uint8 array (messages, bytes).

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
        same = self._same_layout(rows)
        records = rows.reshape(-1).view(self._dtype)
        if not same.all():
            others = np.flatnonzero(~same)
            self._parse([rows[i].tobytes() for i in others.tolist()], positions[others])
            records, positions = records[same], positions[same]
        self._stamps.append(records['sec'].astype(np.int64) * NS_PER_S
                            + records['nanosec'].astype(np.int64))
        self._values.append(records['values'].astype(np.float64))
        self._positions.append(positions)
        self.vectorised += records.size

    def _same_layout(self, rows: np.ndarray) -> np.ndarray:
        """
        Which messages have the layout (bool per message).

        A block of rows is compared as one byte stream, in 8-byte words: the stream XOR
        the first message repeated, masked to the fixed bytes. Only the rows a nonzero word
        touches (none, in a bag of one writer) are then compared byte by byte. Comparing
        structured fields instead costs several times more, one pass per field.
        """
        count, length = rows.shape
        same = np.ones(count, dtype=bool)
        for start in range(0, count, _ROWS_PER_CHECK):
            block = np.ascontiguousarray(rows[start:start + _ROWS_PER_CHECK])
            stream = block.reshape(-1)
            words = stream.size // 8
            template, mask = self._tiles(block.shape[0])
            diff = np.bitwise_xor(stream[:8 * words].view('<u8'), template[:words])
            diff &= mask[:words]
            suspects = np.flatnonzero(diff) * 8
            suspects = np.unique(np.concatenate([suspects // length,
                                                 (suspects + 7) // length]))
            if 8 * words < stream.size:       # the bytes after the last whole word
                suspects = np.union1d(suspects, np.arange((8 * words) // length,
                                                          block.shape[0]))
            suspects = suspects[suspects < block.shape[0]]
            if suspects.size:
                differ = np.bitwise_xor(block[suspects], self._template)
                differ &= self._fixed_mask
                same[start + suspects] = ~differ.any(axis=1)
        return same

    def _tiles(self, rows: int) -> tuple[np.ndarray, np.ndarray]:
        """Return the template and the mask repeated over ``rows`` rows, as 8-byte words."""
        words = rows * self._template.size // 8
        if self._tiled is None or self._tiled[0].size < words:
            rows = max(rows, 2 * (self._tiled[0].size * 8 // self._template.size)
                       if self._tiled is not None else rows)
            rows = min(max(rows, 1), _ROWS_PER_CHECK)
            words = rows * self._template.size // 8
            self._tiled = (np.tile(self._template, rows)[:8 * words].view('<u8'),
                           np.tile(self._fixed_mask, rows)[:8 * words].view('<u8'))
        return self._tiled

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

    def take(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """
        Return :meth:`result` of the messages added since the last take, and forget them.

        The layout and the counts stay: a bag decoded block by block (chunk by chunk) keeps
        only one block's messages, decoded exactly as all of them at once.
        """
        found = self.result()
        self._stamps, self._values, self._positions = [], [], []
        return found


def decode_states(datas: Sequence[bytes]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """
    Decode many CDR-serialized JointState state messages at once.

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
    decoder = StateDecoder()
    decoder.add_messages(list(datas))
    return decoder.result()
