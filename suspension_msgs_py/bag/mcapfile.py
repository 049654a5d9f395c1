"""
One MCAP file of a bag, read through its summary or record by record, every chunk checked.

:class:`McapFile` is what :class:`~suspension_msgs_py.bag.reader.BagReader` reads each file
of a bag through, and what :func:`~suspension_msgs_py.bag.repair.repair` and
:func:`~suspension_msgs_py.bag.upgrade.upgrade` rewrite from. A file with its summary is
read through it (the summary's CRC checked); a file without one (a recorder killed
mid-write), or whose summary fails, through a record-by-record scan
(:mod:`suspension_msgs_py.bag.scan`). Many messages of a few topics are read in bulk
through the chunks' message indexes (:mod:`suspension_msgs_py.bag.chunks`); every chunk
read is checked (:mod:`suspension_msgs_py.bag.integrity`).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import heapq
import io
from pathlib import Path
import struct
from typing import Iterator

from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Header, Message
from suspension_msgs_py.bag.chunks import (iter_indexed, read_indexed, TopicData, Unindexed,
                                           WantedChannel)
from suspension_msgs_py.bag.integrity import (chunk_label, ChunkError, Damage, damaged,
                                              data_crc, data_end, read_indexed_chunk,
                                              summary_crc_ok)
from suspension_msgs_py.bag.layout import (BagError, BagMessage, MAGIC, MESSAGE_ENCODING,
                                           PROFILE)
from suspension_msgs_py.bag.scan import Scan, scan_file

_FOOTER_SIZE = 1 + 8 + 20       # opcode, record length, summary start / offset start / crc


class McapFile:
    """
    One MCAP file of a bag: channels, counts and messages, via its summary if it has one.

    Every chunk read is checked (:mod:`~suspension_msgs_py.bag.integrity`); so are the
    summary's CRC at opening and, where the writer computed it, the data section's. Damage
    found is listed in :attr:`damage`; unless ``salvage``, the first raises
    :class:`~suspension_msgs_py.bag.integrity.BagDamaged` (one line).
    """

    def __init__(self, path: Path, *, salvage: bool = False,
                 directory: Path | None = None) -> None:
        self.path = path
        self.directory = directory or path.parent
        self.salvage = salvage
        self.size = path.stat().st_size
        self.scan: Scan | None = None
        self.damage: list[Damage] = []
        self.indexes_trusted = True
        self.data_verified = False      # the data section's CRC was there and matched
        self.data_section: tuple[int, int] | None = None    # its (end, CRC), if written
        summary = self._read_summary()
        if summary is not None and not summary[4] and sum(summary[3].channel_message_counts
                                                          .values()):
            summary = None          # messages outside chunks: read record by record
        if summary is None:
            self.scan = scan_file(path)
            self.damage.extend(self.scan.damages)
            header = self.scan.header
            schemas, channels = self.scan.schemas, self.scan.channels
            self.counts = {cid: 0 for cid in channels}
            for message in self.scan.messages:
                self.counts[message.channel_id] = self.counts.get(message.channel_id, 0) + 1
            times = [m.log_time for m in self.scan.messages]
            self.start_ns, self.end_ns = (min(times), max(times)) if times else (0, 0)
            self.has_summary = False
            self.chunk_indexes = []
        else:
            header, schemas, channels, statistics, self.chunk_indexes = summary
            self.counts = {cid: statistics.channel_message_counts.get(cid, 0)
                           for cid in channels}
            self.start_ns = statistics.message_start_time
            self.end_ns = statistics.message_end_time
            self.has_summary = True
        self._check_ros2(header, schemas, channels)
        self.schemas, self.channels = schemas, channels
        if self.has_summary:
            self.data_section = self._find_data_end()
        if self.damage and not salvage:
            raise damaged(self.damage[0], self.directory)

    @property
    def truncated(self) -> bool:
        return self.scan is not None and not self.scan.complete

    def _read_summary(self):
        """
        Read what the summary section holds, or None.

        (header, schemas, channels, statistics, chunk indexes). A summary that fails its
        CRC or does not decode is damage (the file is then read record by record).
        """
        with open(self.path, 'rb') as stream:
            head = stream.read(len(MAGIC))
            if head != MAGIC or self.size < 2 * len(MAGIC) + _FOOTER_SIZE:
                return None
            stream.seek(-(len(MAGIC) + _FOOTER_SIZE), io.SEEK_END)
            tail = stream.read()
            if tail[-len(MAGIC):] != MAGIC or tail[0] != Opcode.FOOTER:
                return None
            summary_start, _, crc = struct.unpack_from('<QQI', tail, 9)
            footer_at = self.size - len(MAGIC) - _FOOTER_SIZE
            if summary_start == 0:
                return None         # no summary written
            if not len(MAGIC) <= summary_start <= footer_at:
                self.damage.append(Damage(self.path, footer_at, (
                    f'the footer places the summary at byte {summary_start}, outside the '
                    f'file; the file is read record by record')))
                return None
            stream.seek(summary_start)
            if not summary_crc_ok(tail[:_FOOTER_SIZE - 4],
                                  stream.read(footer_at - summary_start), crc):
                self.damage.append(Damage(self.path, summary_start, (
                    'the summary section fails its CRC; the file is read record by record')))
                return None
            try:
                stream.seek(0)
                reader = make_reader(stream)
                summary = reader.get_summary()
                header = reader.get_header()
            except Exception:   # noqa: BLE001 - a summary that does not decode: scan
                self.damage.append(Damage(self.path, summary_start, (
                    'the summary section does not decode; the file is read record by '
                    'record')))
                return None
            if summary is None or summary.statistics is None:
                return None
        return (header, summary.schemas, summary.channels, summary.statistics,
                summary.chunk_indexes)

    def _find_data_end(self) -> tuple[int, int] | None:
        """Return (end, CRC) of the data section where the writer computed its CRC."""
        with open(self.path, 'rb') as stream:
            stream.seek(-(len(MAGIC) + _FOOTER_SIZE - 9), io.SEEK_END)
            (summary_start,) = struct.unpack('<Q', stream.read(8))
            found = data_end(stream, self.size, summary_start)
        return None if found is None or found[1] == 0 else found

    def _data_crc(self) -> int:
        with open(self.path, 'rb') as stream:
            return data_crc(stream, self.data_section[0])

    def _check_data_section(self, actual: int | None = None) -> bool:
        """
        Check the data section's CRC (``actual``, computed here if None); True if it matches.

        A mismatch is located: each chunk that fails its own checks is damage; when all
        pass, the damage is outside the chunks' records (a message index, a record between
        chunks) and the message indexes are no longer used. Raises BagDamaged unless
        salvaging.
        """
        if self.data_section is None or self.data_verified:
            return True
        end, expected = self.data_section
        if (self._data_crc() if actual is None else actual) == expected:
            self.data_verified = True
            return True
        self.indexes_trusted = False
        before = len(self.damage)
        salvage, self.salvage = self.salvage, True
        try:
            self._verify_chunks()
        finally:
            self.salvage = salvage
        if len(self.damage) == before:
            self.damage.append(Damage(self.path, 0, (
                f'the data section (bytes 0..{end}) fails its CRC, yet every chunk passes '
                f'its own: a message index or a record between chunks is damaged')))
        if not salvage:
            raise damaged(self.damage[before], self.directory)
        return False

    def _check_ros2(self, header: Header | None, schemas, channels) -> None:
        if header is not None and header.profile != PROFILE:
            raise BagError(f'{self.path}: MCAP profile {header.profile!r}, not {PROFILE!r}: '
                           f'not a rosbag2 bag')
        for channel in channels.values():
            if channel.message_encoding != MESSAGE_ENCODING:
                raise BagError(f'{self.path}: topic {channel.topic} is encoded as '
                               f'{channel.message_encoding!r}, not {MESSAGE_ENCODING!r}')
            if channel.schema_id not in schemas:
                raise BagError(f'{self.path}: topic {channel.topic} has no schema')

    def type_of(self, channel_id: int) -> str:
        return self.schemas[self.channels[channel_id].schema_id].name

    def _chunk(self, stream, number: int, chunk_index) -> list | None:
        """
        Return the records of one indexed chunk; None (damage noted) if it is damaged.

        Raises BagDamaged for damage unless salvaging.
        """
        try:
            return read_indexed_chunk(stream, number, chunk_index, self.size, self.channels)
        except ChunkError as exc:
            damage = Damage(self.path, chunk_index.chunk_start_offset,
                            f'{chunk_label(number, chunk_index)}: {exc}',
                            chunk_index.message_start_time, chunk_index.message_end_time,
                            chunk_index.chunk_length)
            if all(d.offset != damage.offset for d in self.damage):
                self.damage.append(damage)
            if not self.salvage:
                raise damaged(damage, self.directory) from None
            return None

    def verify(self) -> list[Damage]:
        """Check every chunk (each decompressed once) and the data section's CRC; all damage."""
        if self.scan is None:
            self._verify_chunks()
            salvage, self.salvage = self.salvage, True
            try:
                self._check_data_section()
            finally:
                self.salvage = salvage
        return list(self.damage)

    def _verify_chunks(self) -> None:
        with open(self.path, 'rb') as stream:
            salvage, self.salvage = self.salvage, True
            try:
                for number, chunk_index in enumerate(self.chunk_indexes):
                    self._chunk(stream, number, chunk_index)
            finally:
                self.salvage = salvage

    def messages(self, topics: set[str] | None) -> Iterator[BagMessage]:
        """Yield this file's messages in log-time order (file order among equal times)."""
        def wanted(channel: Channel) -> bool:
            return topics is None or channel.topic in topics

        if self.scan is not None:
            chosen = [m for m in self.scan.messages
                      if m.channel_id in self.channels and wanted(self.channels[m.channel_id])]
            chosen.sort(key=lambda m: m.log_time)          # stable: file order kept
            for m in chosen:
                channel = self.channels[m.channel_id]
                yield BagMessage(channel.topic, self.type_of(m.channel_id), m.log_time,
                                 m.publish_time, m.data)
            return
        cids = {cid for cid, channel in self.channels.items() if wanted(channel)}
        order = sorted(enumerate(self.chunk_indexes),
                       key=lambda item: (item[1].message_start_time, item[0]))
        pending: list[tuple[int, int, Message]] = []
        sequence = 0
        with open(self.path, 'rb') as stream:
            following = 0
            while following < len(order) or pending:
                # Load every chunk that may hold a message as early as the next pending one.
                while following < len(order) and (
                        not pending or order[following][1].message_start_time <= pending[0][0]):
                    number, chunk_index = order[following]
                    following += 1
                    offsets = chunk_index.message_index_offsets
                    if offsets and not cids.intersection(offsets):
                        continue        # indexed, and none of the wanted channels
                    for record in self._chunk(stream, number, chunk_index) or ():
                        if isinstance(record, Message) and record.channel_id in cids:
                            heapq.heappush(pending, (record.log_time, sequence, record))
                            sequence += 1
                if pending:
                    _, _, m = heapq.heappop(pending)
                    channel = self.channels[m.channel_id]
                    yield BagMessage(channel.topic, self.type_of(m.channel_id), m.log_time,
                                     m.publish_time, m.data)

    def read_indexed(self, topics: set[str], rows: set[str]) -> dict[str, TopicData] | None:
        """
        Read this file's messages of ``topics`` through its chunk index, or None.

        See :func:`~suspension_msgs_py.bag.chunks.read_indexed`. None as well for a file
        with damage found, or whose message indexes are not to be trusted: those are read
        chunk by chunk, each checked.
        """
        if self.damage or not self.indexes_trusted:
            return None
        wanted = {cid: WantedChannel(channel.topic, self.type_of(cid), channel.topic in rows)
                  for cid, channel in self.channels.items() if channel.topic in topics}
        if self.data_section is None or self.data_verified:
            return read_indexed(self.path, self.chunk_indexes, wanted, self.counts,
                                check_crcs=self.data_section is None)
        # The data section's CRC covers every chunk's bytes, at a fifth of the cost of their
        # own CRCs (over the uncompressed records): computed beside the reading, and what
        # was read is kept only if it matches.
        with ThreadPoolExecutor(1) as pool:
            actual = pool.submit(self._data_crc)
            found = read_indexed(self.path, self.chunk_indexes, wanted, self.counts,
                                 check_crcs=False)
            if not self._check_data_section(actual.result()):
                return None
        return found

    def iter_indexed(self, topics: set[str], rows: set[str]) -> Iterator[dict[str, TopicData]]:
        """
        Yield this file's messages of ``topics`` chunk by chunk, through its chunk index.

        See :func:`~suspension_msgs_py.bag.chunks.iter_indexed`; raises
        :class:`~suspension_msgs_py.bag.chunks.Unindexed` where :meth:`read_indexed` returns
        None, the data section's CRC (where the writer computed one) checked after the last
        chunk, beside the reading.
        """
        if self.damage or not self.indexes_trusted:
            raise Unindexed(self.path)
        wanted = {cid: WantedChannel(channel.topic, self.type_of(cid), channel.topic in rows)
                  for cid, channel in self.channels.items() if channel.topic in topics}
        if self.data_section is None or self.data_verified:
            yield from iter_indexed(self.path, self.chunk_indexes, wanted, self.counts,
                                    check_crcs=self.data_section is None)
            return
        with ThreadPoolExecutor(1) as pool:
            actual = pool.submit(self._data_crc)
            yield from iter_indexed(self.path, self.chunk_indexes, wanted, self.counts,
                                    check_crcs=False)
            if self.data_section[1] != actual.result():
                raise Unindexed(self.path)      # read again the checked way, which says why
            self.data_verified = True
