"""
The ``/road`` layout: chunks of road samples as trajectory_msgs/JointTrajectory, in CDR.

A chunk is one ``trajectory_msgs/msg/JointTrajectory`` (:data:`ROAD_TYPE`), the type used
as it defines itself:

- ``header.stamp``: the sim time of the chunk's first road-grid instant (grid index
  ``first_index``, so ``first_index * grid_ns``); ``header.frame_id``: :data:`ROAD_FRAME`.
- ``joint_names``: the road tracks, one per wheel line, in the model's order
  (``suspension_sim.models.base.Track``: ``['road']`` for the quarter car, ``['front',
  'rear']`` for the half car).
- ``points``: one ``JointTrajectoryPoint`` per grid instant ``i`` of the chunk:
  ``positions`` = the height (m) of each track there, ``velocities`` = its vertical
  velocity (m/s), one entry per joint name; ``accelerations`` and ``effort`` empty;
  ``time_from_start`` = ``i * grid_ns``, exact integer nanoseconds from the stamp (the grid
  spacing, :func:`suspension_msgs_py.timebase.grid_interval`).

Bags recorded before carry the older layout (:data:`LEGACY_ROAD_TYPE`): a
``sensor_msgs/JointState`` with ``name = ['road']``, the heights in ``position``, the
velocities in ``velocity`` and ``effort = [grid_ns]`` (or ``[grid_ns, first_index]``).
:func:`decode_road` reads both, by the type the bag names; :func:`upgrade_road` turns an
older chunk into this layout (the player replays old bags with it).

Encoded and decoded here, without rclpy: the road node publishes the bytes and the plant
subscribes raw, because rclpy builds and reads 500 nested point messages per chunk about
100 times slower (docs/ros-conventions.md has the measurement). The bytes equal what rmw
serializes for the same message (tests/test_road_layout.py compares them with rclpy's).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import struct
from typing import Sequence

import numpy as np
from suspension_msgs_py.cdr import _Cdr, _CDR_HEADER, parse_joint_state
from suspension_msgs_py.timebase import NS_PER_S
from suspension_msgs_py.topics import ROAD, TOPIC_TYPES

ROAD_TYPE = TOPIC_TYPES[ROAD]
LEGACY_ROAD_TYPE = 'sensor_msgs/msg/JointState'
ROAD_TYPES = (ROAD_TYPE, LEGACY_ROAD_TYPE)
ROAD_FRAME = 'road'
#: The track name of the older layout (one track, the quarter car's).
LEGACY_TRACK = 'road'
_LITTLE_ENDIAN = b'\x00\x01\x00\x00'


@dataclass(frozen=True)
class RoadChunk:
    """
    One chunk of road samples on the road grid.

    ``heights[t][i]`` (m) and ``velocities[t][i]`` (m/s) are track ``tracks[t]`` at grid index
    ``first_index + i``, as lists of floats (what the plant's float arithmetic takes);
    ``grid_ns`` is the grid spacing (ns).
    """

    first_index: int
    grid_ns: int
    tracks: tuple[str, ...]
    heights: tuple[list[float], ...]
    velocities: tuple[list[float], ...]

    def __len__(self) -> int:
        return len(self.heights[0])

    @property
    def last_index(self) -> int:
        return self.first_index + len(self) - 1

    def track(self, name: str) -> tuple[list[float], list[float]]:
        """``(heights, velocities)`` of track ``name``; ValueError if the chunk lacks it."""
        try:
            t = self.tracks.index(name)
        except ValueError:
            raise ValueError(f'road message has tracks {list(self.tracks)!r}, no {name!r}') \
                from None
        return self.heights[t], self.velocities[t]


# -- writing -----------------------------------------------------------------------------
@lru_cache(maxsize=None)
def _point_dtype(tracks: int, order: str) -> np.dtype:
    """
    One point that starts 8-byte aligned (every point after the first does).

    ``positions`` count, padding, the values, the same for ``velocities``, the empty
    ``accelerations`` and ``effort`` counts, then ``time_from_start`` (int32 s, uint32 ns).
    """
    values = 8 * tracks
    fields = {'n_positions': (order + 'u4', 0), 'positions': ((order + 'f8', (tracks,)), 8),
              'n_velocities': (order + 'u4', 8 + values),
              'velocities': ((order + 'f8', (tracks,)), 16 + values),
              'n_accelerations': (order + 'u4', 16 + 2 * values),
              'n_effort': (order + 'u4', 20 + 2 * values),
              'sec': (order + 'i4', 24 + 2 * values), 'nanosec': (order + 'u4', 28 + 2 * values)}
    return np.dtype({'names': list(fields), 'formats': [f for f, _ in fields.values()],
                     'offsets': [o for _, o in fields.values()], 'itemsize': 32 + 2 * values})


class _Writer:
    """Little-endian plain CDR into a bytearray; zero padding."""

    def __init__(self) -> None:
        self.data = bytearray(_LITTLE_ENDIAN)

    def align(self, size: int) -> None:
        self.data += bytes(-(len(self.data) - _CDR_HEADER) % size)

    def pack(self, code: str, *values) -> None:
        """Pack ``values`` by ``code`` (one struct type letter, repeated), aligned to it."""
        self.align(struct.calcsize(code[-1]))
        self.data += struct.pack('<' + code, *values)

    def string(self, text: str) -> None:
        raw = text.encode('utf-8') + b'\x00'
        self.pack('I', len(raw))
        self.data += raw

    def float64s(self, values: Sequence[float]) -> None:
        self.pack('I', len(values))
        if values:
            self.pack('d' * len(values), *values)


def encode_road(first_index: int, grid_ns: int, tracks: Sequence[str],
                heights: Sequence[Sequence[float]],
                velocities: Sequence[Sequence[float]]) -> bytes:
    """
    Return the CDR bytes of the chunk from grid index ``first_index``, stamped at its instant.

    ``heights[t]`` and ``velocities[t]`` are track ``tracks[t]``'s samples, all of one length.
    ValueError for no track, a repeated track, unequal lengths or no sample.
    """
    _check_tracks(tracks)
    if len(heights) != len(tracks) or len(velocities) != len(tracks):
        raise ValueError(f'road chunk of {len(tracks)} tracks with {len(heights)} height and '
                         f'{len(velocities)} velocity rows')
    count = len(heights[0])
    if not count or any(len(row) != count for row in (*heights, *velocities)):
        raise ValueError('road chunk without samples or with rows of unequal lengths')
    writer = _Writer()
    writer.pack('iI', *divmod(first_index * grid_ns, NS_PER_S))
    writer.string(ROAD_FRAME)
    writer.pack('I', len(tracks))
    for name in tracks:
        writer.string(name)
    writer.pack('I', count)
    offsets = np.arange(count, dtype=np.int64) * grid_ns
    # The first point as it falls; then every point starts 8-byte aligned, one stride each.
    writer.float64s([float(row[0]) for row in heights])
    writer.float64s([float(row[0]) for row in velocities])
    writer.pack('II', 0, 0)
    writer.pack('iI', 0, 0)
    writer.align(8)
    points = np.zeros(count - 1, _point_dtype(len(tracks), '<'))
    points['n_positions'] = points['n_velocities'] = len(tracks)
    points['positions'] = np.asarray(heights, dtype=np.float64)[:, 1:].T
    points['velocities'] = np.asarray(velocities, dtype=np.float64)[:, 1:].T
    points['sec'], points['nanosec'] = np.divmod(offsets[1:], NS_PER_S)
    return bytes(writer.data) + points.tobytes()


def _check_tracks(tracks: Sequence[str]) -> None:
    if not tracks or len(set(tracks)) != len(tracks) or not all(tracks):
        raise ValueError(f'road message needs distinct, non-empty track names (got '
                         f'{list(tracks)!r})')


# -- reading -----------------------------------------------------------------------------
def decode_road(data: bytes, grid_ns: int | None, type_name: str = ROAD_TYPE) -> RoadChunk:
    """
    Read one ``/road`` message of either layout (``type_name``: the type it was sent as).

    ``grid_ns`` is the reader's road-grid spacing: a chunk on another grid, a stamp off the
    grid, a point whose ``time_from_start`` is not its index times the spacing or whose
    ``positions`` and ``velocities`` do not hold one value per track raise ValueError
    (None: take the chunk's own, which a chunk of one JointTrajectory point does not tell).
    The values are exactly the float64 sent.
    """
    if type_name == ROAD_TYPE:
        return _decode_trajectory(data, grid_ns)
    if type_name == LEGACY_ROAD_TYPE:
        return _decode_legacy(data, grid_ns)
    raise ValueError(f'road message of type {type_name}: expected {" or ".join(ROAD_TYPES)}')


def _first_index(stamp_ns: int, grid_ns: int) -> int:
    first, off_grid = divmod(stamp_ns, grid_ns)
    return _off_grid() if off_grid else first


def _off_grid() -> int:
    raise ValueError('road message stamp is not on its grid index')


def _grid_mismatch(found: int, grid_ns: int) -> ValueError:
    return ValueError(f"road grid interval {found} ns differs from the reader's {grid_ns} ns "
                      f'(check step and substeps)')


def _decode_trajectory(data: bytes, grid_ns: int | None) -> RoadChunk:
    cdr = _Cdr(data)
    stamp_ns = cdr.stamp_ns()
    cdr.string()                                    # frame_id
    tracks = tuple(cdr.strings())
    _check_tracks(tracks)
    count = cdr.uint32()
    if not count:
        raise ValueError('road message without points')
    # The first point as it falls, then the rest through one strided view.
    first_values = _read_point(cdr, 0, tracks)
    if first_values[2] != 0:
        raise ValueError('road point 0: time_from_start is not 0')
    cdr.align(8)
    dtype = _point_dtype(len(tracks), cdr.order)
    rest = count - 1
    points = None
    if cdr.pos + rest * dtype.itemsize <= len(data):
        points = np.frombuffer(data, dtype, rest, cdr.pos)
        counts = np.stack([points['n_positions'], points['n_velocities']])
        if np.any(counts != len(tracks)) or np.any(points['n_accelerations']) \
                or np.any(points['n_effort']):
            points = None
    if points is None:      # a point off the layout: read them one by one to say which
        for i in range(1, count):
            _read_point(cdr, i, tracks)
        raise ValueError(f'road message of {len(data)} bytes ends inside its {count} points')
    offsets = points['sec'].astype(np.int64) * NS_PER_S + points['nanosec'].astype(np.int64)
    if grid_ns is None:
        if not rest:
            raise ValueError('road message of one point: its grid spacing is unknown')
        grid_ns = int(offsets[0])
        if grid_ns <= 0:
            raise ValueError(f'road grid interval {grid_ns} ns is not positive')
    if rest:
        expected = np.arange(1, count, dtype=np.int64) * grid_ns
        wrong = np.flatnonzero(offsets != expected)
        if wrong.size:
            if wrong[0] == 0:
                raise _grid_mismatch(int(offsets[0]), grid_ns)
            i = int(wrong[0]) + 1
            raise ValueError(f'road point {i}: time_from_start {int(offsets[i - 1])} ns is not '
                             f'{i} x the grid interval ({grid_ns} ns)')
    first = _first_index(stamp_ns, grid_ns)
    heights = tuple([first_values[0][t]] + points['positions'][:, t].tolist()
                    for t in range(len(tracks)))
    velocities = tuple([first_values[1][t]] + points['velocities'][:, t].tolist()
                       for t in range(len(tracks)))
    return RoadChunk(first, grid_ns, tracks, heights, velocities)


def _read_point(cdr: _Cdr, i: int, tracks: tuple[str, ...]) -> tuple[list, list, int]:
    """Read point ``i`` where ``cdr`` stands: ``(positions, velocities, offset ns)``."""
    values = []
    for _ in range(2):
        start, size = cdr.float64s()
        if size != len(tracks):
            raise _point_error(i, size, tracks)
        values.append(cdr.values(start, size).tolist())
    if cdr.uint32() or cdr.uint32():
        raise ValueError(f'road point {i} has accelerations or effort (the layout leaves '
                         f'them empty)')
    return values[0], values[1], cdr.stamp_ns()


def _point_error(i: int, size: int, tracks: tuple[str, ...]) -> ValueError:
    return ValueError(f'road point {i} holds {size} values for {len(tracks)} tracks '
                      f'{list(tracks)!r}')


def _decode_legacy(data: bytes, grid_ns: int | None) -> RoadChunk:
    """Read the older layout: JointState, ``effort = [grid_ns]`` or ``[grid_ns, first]``."""
    fields = parse_joint_state(data)
    if fields.names != (LEGACY_TRACK,) or len(fields.effort) not in (1, 2):
        raise ValueError('road message without the road chunk layout')
    own_grid = int(fields.effort[0])
    if grid_ns is not None and own_grid != grid_ns:
        raise _grid_mismatch(own_grid, grid_ns)
    if own_grid <= 0:
        raise ValueError(f'road grid interval {own_grid} ns is not positive')
    if len(fields.position) != len(fields.velocity) or not len(fields.position):
        raise ValueError('road message with unequal height and velocity counts')
    first = _first_index(fields.stamp_ns, own_grid)
    if len(fields.effort) == 2 and int(fields.effort[1]) != first:
        _off_grid()
    return RoadChunk(first, own_grid, (LEGACY_TRACK,), (fields.position.tolist(),),
                     (fields.velocity.tolist(),))


def upgrade_road(data: bytes, type_name: str) -> bytes:
    """Return a ``/road`` message of ``type_name`` in this layout (unchanged if it is)."""
    if type_name == ROAD_TYPE:
        return data
    chunk = decode_road(data, None, type_name)
    return encode_road(chunk.first_index, chunk.grid_ns, chunk.tracks, chunk.heights,
                       chunk.velocities)
