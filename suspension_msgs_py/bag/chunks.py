"""
Bulk reading of an indexed MCAP file, payloads gathered with array indexing.

Chunks are found through the summary's chunk index, records through each chunk's message
index. Each chunk is checked as :mod:`~suspension_msgs_py.bag.integrity` checks it (fields
against its index, size, CRC); anything that does not check sends the caller to the
chunk-by-chunk reading, which names the damage.

What :meth:`~suspension_msgs_py.bag.reader.BagReader.read_topics` uses on the files the
writer closed: each chunk holding a wanted topic is decompressed once, the topic's message
records are located through the chunk's message index, and the payloads of one length
become one uint8 array (messages, bytes) with one indexing operation, instead of one
record object per message from the MCAP library's reader.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
import struct
from typing import Iterator, Mapping, NamedTuple, Sequence

from mcap.records import ChunkIndex
import numpy as np
from suspension_msgs_py.bag.integrity import check_crc, ChunkError, decompress, parse_chunk
from suspension_msgs_py.bag.layout import BagMessage

# MCAP records inside a chunk (https://mcap.dev/spec): opcode, record length, then for a
# Message channel id (u16), sequence (u32), log time and publish time (u64): 22 bytes.
_OPCODE_MESSAGE = 0x05
_OPCODE_MESSAGE_INDEX = 0x07
_RECORD_HEAD = 9
_MESSAGE_HEAD = 22
_MESSAGE_TIMES = _RECORD_HEAD + 2 + 4       # where log time and publish time start


@dataclass
class TopicData:
    """
    One topic's messages as read in bulk.

    ``rows`` holds blocks of payloads of one length each, as C-contiguous uint8 arrays
    (messages, bytes), in file order; ``messages`` the others as
    :class:`~suspension_msgs_py.bag.layout.BagMessage`, in log-time order (recording order
    among equal times).
    """

    rows: list[np.ndarray] = field(default_factory=list)
    messages: list[BagMessage] = field(default_factory=list)


class WantedChannel(NamedTuple):
    """A channel to read: its topic, its type and whether its payloads come as rows."""

    topic: str
    type_name: str
    as_rows: bool


class Unindexed(Exception):
    """A file cannot be read through its chunk index (the caller reads it another way)."""


def read_indexed(path: Path, chunk_indexes: Sequence[ChunkIndex],
                 channels: Mapping[int, WantedChannel],
                 counts: Mapping[int, int], *, check_crcs: bool = True
                 ) -> dict[str, TopicData] | None:
    """
    Return the messages of ``channels`` (channel id -> what to read) of an indexed MCAP file.

    ``counts`` are the file's messages per channel (its statistics). ``check_crcs``: check
    each chunk's CRC (False only where the data section's CRC, checked, covers the chunks'
    bytes already). None when the file
    does not allow bulk reading (no chunk index, messages outside chunks, an unknown
    compression, a record that does not decode): the caller then reads the messages one
    by one.
    """
    found = {wanted.topic: TopicData() for wanted in channels.values()}
    timed: dict[str, list[tuple[int, int, BagMessage]]] = {topic: [] for topic in found}
    try:
        for rows, chunk_timed in _chunk_parts(path, chunk_indexes, channels, counts,
                                              check_crcs):
            for topic, data in found.items():
                data.rows.extend(rows[topic])
                timed[topic].extend(chunk_timed[topic])
    except Unindexed:
        return None
    for topic, data in found.items():
        data.messages = [message for *_, message in sorted(timed[topic])]
    return found


def iter_indexed(path: Path, chunk_indexes: Sequence[ChunkIndex],
                 channels: Mapping[int, WantedChannel], counts: Mapping[int, int], *,
                 check_crcs: bool = True) -> Iterator[dict[str, TopicData]]:
    """
    Yield the messages of ``channels`` chunk by chunk, as :func:`read_indexed` reads them.

    One dict (topic -> :class:`TopicData` of that chunk, messages in log-time order) per
    chunk holding a wanted channel, in file order: only one chunk's records are in memory
    (and the two decompressing ahead). Raises :class:`Unindexed` where :func:`read_indexed`
    returns None, possibly after some chunks were yielded (then the caller starts over
    another way).
    """
    for rows, timed in _chunk_parts(path, chunk_indexes, channels, counts, check_crcs):
        yield {topic: TopicData(rows[topic], [message for *_, message in sorted(timed[topic])])
               for topic in rows}


def _chunk_parts(path: Path, chunk_indexes: Sequence[ChunkIndex],
                 channels: Mapping[int, WantedChannel], counts: Mapping[int, int],
                 check_crcs: bool) -> Iterator[tuple[dict, dict]]:
    """
    Yield each chunk's (topic -> row blocks, topic -> [(log time, order, message)]).

    ``order`` counts the messages from the file's start. Raises :class:`Unindexed` for a
    file that does not allow bulk reading (see :func:`read_indexed`).
    """
    if not chunk_indexes:
        raise Unindexed(path)
    topics = {wanted.topic for wanted in channels.values()}
    indexed = dict.fromkeys(channels, 0)
    order = 0
    try:
        with open(path, 'rb') as stream, ThreadPoolExecutor(1) as pool:
            for chunk_index, cids, records, index_bytes in _chunks(stream, chunk_indexes,
                                                                   channels, pool,
                                                                   check_crcs):
                part = {topic: TopicData() for topic in topics}
                timed: dict[str, list] = {topic: [] for topic in topics}
                for cid in cids:
                    position = (chunk_index.message_index_offsets[cid]
                                - chunk_index.chunk_start_offset - chunk_index.chunk_length)
                    entries = _message_index(index_bytes, position, cid)
                    if entries is None:
                        raise Unindexed(path)
                    indexed[cid] += len(entries)
                    wanted = channels[cid]
                    if not _gather(records, entries, cid, wanted, part[wanted.topic],
                                   timed[wanted.topic], order):
                        raise Unindexed(path)
                    order += len(entries)
                yield {topic: data.rows for topic, data in part.items()}, timed
    except (OSError, ValueError, IndexError, OverflowError, struct.error, _Unreadable):
        raise Unindexed(path) from None
    if any(indexed[cid] != counts.get(cid, 0) for cid in channels):
        raise Unindexed(path)       # some messages are not in indexed chunks


#: Chunks read and decompressing ahead of the one being gathered.
_AHEAD = 2


class _Unreadable(Exception):
    """A chunk that does not decode: the caller reads the file the slow way."""


def _chunks(stream, chunk_indexes: Sequence[ChunkIndex], channels: Mapping[int, WantedChannel],
            pool: ThreadPoolExecutor, check_crcs: bool) -> Iterator[tuple]:
    """
    Yield ``(chunk index, wanted channel ids, records, message index bytes)`` per chunk.

    Only chunks with a wanted channel; ``records`` as uint8. Each chunk is decompressed in
    ``pool`` while the caller gathers the one before: the decompressors release the GIL,
    so reading a bag keeps two cores busy instead of one.
    """
    pending: deque = deque()
    for chunk_index in chunk_indexes:
        cids = [cid for cid in channels if cid in chunk_index.message_index_offsets]
        if not cids:
            continue
        compressed = _read_chunk(stream, chunk_index)
        if compressed is None:
            raise _Unreadable(chunk_index.chunk_start_offset)
        stream.seek(chunk_index.chunk_start_offset + chunk_index.chunk_length)
        index_bytes = stream.read(chunk_index.message_index_length)
        compression, data, size, crc = compressed
        pending.append((chunk_index, cids,
                        pool.submit(_records, compression, data, size, crc if check_crcs else 0),
                        index_bytes))
        if len(pending) > _AHEAD:
            yield _finished(pending.popleft())
    while pending:
        yield _finished(pending.popleft())


def _finished(item: tuple) -> tuple:
    chunk_index, cids, future, index_bytes = item
    records = future.result()
    if records is None:
        raise _Unreadable(chunk_index.chunk_start_offset)
    return chunk_index, cids, records, index_bytes


#: Byte offsets, from a record's start, of a Message record's length and channel id.
_LENGTH_BYTES = np.arange(1, 9)
_CHANNEL_BYTES = np.arange(_RECORD_HEAD, _RECORD_HEAD + 2)


def _read_chunk(stream, chunk_index: ChunkIndex) -> tuple[str, bytes, int, int] | None:
    """
    Return the compression, compressed records, their size and CRC of a chunk; None if bad.

    Its fields must agree with ``chunk_index``.
    """
    stream.seek(chunk_index.chunk_start_offset)
    raw = stream.read(chunk_index.chunk_length)
    try:
        chunk = parse_chunk(raw, chunk_index)
    except ChunkError:
        return None
    return chunk.compression, chunk.data, chunk.uncompressed_size, chunk.uncompressed_crc


def _records(compression: str, data: bytes, uncompressed_size: int,
             crc: int) -> np.ndarray | None:
    """
    Return a chunk's decompressed records as uint8; None unless they check.

    Their size and CRC: the CRC is computed here, in the decompressing thread (zlib
    releases the GIL too).
    """
    try:
        records = decompress(compression, data, uncompressed_size)
        check_crc(records, crc)
    except ChunkError:
        return None
    return np.frombuffer(records, np.uint8)


def _message_index(index_bytes: bytes, position: int, cid: int) -> np.ndarray | None:
    """(log_time, offset) pairs of a MessageIndex record, as an (n, 2) uint64 array."""
    if position < 0 or index_bytes[position] != _OPCODE_MESSAGE_INDEX:
        return None
    channel, size = struct.unpack_from('<HI', index_bytes, position + _RECORD_HEAD)
    if channel != cid or size % 16:
        return None
    start = position + _RECORD_HEAD + 6
    return np.frombuffer(index_bytes, '<u8', size // 8, start).reshape(-1, 2)


def _rows(records: np.ndarray, starts: np.ndarray, size: int) -> np.ndarray:
    """
    Return the payloads of ``size`` bytes at ``starts`` as a C-contiguous (n, size) copy.

    Gathered from a view of every window of ``size`` bytes, built directly:
    ``sliding_window_view`` checks its arguments at a cost that shows at one call per
    chunk and topic.
    """
    windows = np.ndarray((records.size - size + 1, size), np.uint8, records, 0, (1, 1))
    return windows[starts]


def _gather(records: np.ndarray, entries: np.ndarray, cid: int, wanted: WantedChannel,
            into: TopicData, timed: list[tuple[int, int, BagMessage]], order: int) -> bool:
    """
    Append the payloads of the Message records at ``entries``' offsets.

    To ``into`` as rows, or to ``timed`` as (log time, order, message). False if a record
    is not what it should be.
    """
    offsets = entries[:, 1].astype(np.int64)
    if offsets.size == 0:
        return True
    if offsets.min() < 0 or offsets.max() + _RECORD_HEAD + _MESSAGE_HEAD > records.size:
        return False
    if np.any(np.diff(offsets) <= 0) or not np.all(records[offsets] == _OPCODE_MESSAGE):
        return False        # the writer indexes each record once, in file order
    lengths = records[offsets[:, None] + _LENGTH_BYTES].view('<u8').ravel()
    channels = records[offsets[:, None] + _CHANNEL_BYTES].view('<u2').ravel()
    if not np.all(channels == cid) or np.any(lengths < _MESSAGE_HEAD):
        return False
    starts = offsets + _RECORD_HEAD + _MESSAGE_HEAD
    sizes = (lengths - _MESSAGE_HEAD).astype(np.int64)
    if np.any(starts + sizes > records.size):
        return False
    one_by_one = range(offsets.size)
    if wanted.as_rows:
        if sizes[0] > 0 and np.all(sizes == sizes[0]):     # the usual case: one length
            into.rows.append(_rows(records, starts, int(sizes[0])))
            return True
        for size in np.unique(sizes[sizes > 0]).tolist():
            into.rows.append(_rows(records, starts[sizes == size], size))
        one_by_one = np.flatnonzero(sizes == 0).tolist()
    for i in one_by_one:
        start, size = int(starts[i]), int(sizes[i])
        log_time, publish_time = struct.unpack_from('<QQ', records,
                                                    int(offsets[i]) + _MESSAGE_TIMES)
        timed.append((log_time, order + i, BagMessage(
            wanted.topic, wanted.type_name, log_time, publish_time,
            records[start:start + size].tobytes())))
    return True
