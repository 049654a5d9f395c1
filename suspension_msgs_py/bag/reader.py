"""
Reading a rosbag2 bag directory (or one ``.mcap`` file) written with MCAP storage.

A file with its summary is read through it; a file without one (a recorder killed
mid-write) through a record-by-record scan (:mod:`suspension_msgs_py.bag.scan`). Many
messages of a few topics are read in bulk through the chunks' message indexes
(:mod:`suspension_msgs_py.bag.chunks`).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import heapq
import io
import os
from pathlib import Path
import struct
from typing import Iterable, Iterator

from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Header, Message
from suspension_msgs_py.bag.chunks import read_indexed, TopicData, WantedChannel
from suspension_msgs_py.bag.integrity import (chunk_label, ChunkError, Damage, damaged,
                                              data_crc, data_end, read_indexed_chunk,
                                              summary_crc_ok)
from suspension_msgs_py.bag.layout import (BagError, BagMessage, MAGIC, MESSAGE_ENCODING,
                                           METADATA_FILE, PROFILE, STORAGE_IDENTIFIER, TopicInfo)
from suspension_msgs_py.bag.scan import Scan, scan_file
import yaml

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
                    if not cids.intersection(chunk_index.message_index_offsets):
                        continue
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


class BagReader:
    """
    Read a rosbag2 bag directory (or one ``.mcap`` file) written with MCAP storage.

    Parameters
    ----------
    path : path-like
        The bag directory (its ``metadata.yaml`` lists the files; without one, its
        ``*.mcap`` files are read) or a single ``.mcap`` file.
    allow_truncated : bool
        Read what a file cut short (a recorder killed mid-write) holds instead of raising:
        every message of its completed chunks. :attr:`truncation` then says what was lost.

    Attributes
    ----------
    metadata : dict or None
        The parsed ``metadata.yaml`` (top key ``rosbag2_bagfile_information``), or None.
    files : list of Path
        The MCAP files, in order.
    summary_present : bool
        Every file has its MCAP summary (index and statistics) section.
    truncation : str or None
        One line describing the cut when a file is truncated (only with
        ``allow_truncated``; otherwise that line is the :class:`BagError`).

    Raises
    ------
    BagError
        One line: no such directory or file, not an MCAP file, an MCAP file that is not a
        rosbag2 (``ros2`` profile, ``cdr`` channels) bag, or a truncated file;
        :class:`~suspension_msgs_py.bag.integrity.BagDamaged` (naming the file, the byte
        offset and chunk, and what to do) for damage, at opening or when the damaged
        chunk is read.

    salvage : bool
        Read what a damaged file still holds instead of raising: every message of its
        intact chunks (a truncated file too). :attr:`damage` then lists what was skipped,
        as it is found (:meth:`verify` finds it all at once).

    A bag is never modified by reading it. Every chunk read is checked against its CRC
    and its index; the summary against its CRC; the data section against its CRC where
    the writer computed one (:mod:`~suspension_msgs_py.bag.integrity`).

    """

    def __init__(self, path: str | os.PathLike, *, allow_truncated: bool = False,
                 salvage: bool = False) -> None:
        self.path = Path(path)
        self.directory, self.files, self.metadata = locate(self.path)
        self.salvage = salvage
        self._files = [_open_file(p, salvage, self.directory) for p in self.files]
        cut = [f.scan for f in self._files if f.truncated]
        self.truncation = None
        if cut:
            self.truncation = cut[0].truncation(self.directory)
            if not (allow_truncated or salvage):
                raise BagError(self.truncation)
        self.summary_present = all(f.has_summary for f in self._files)

    @property
    def damage(self) -> list[Damage]:
        """Damage found so far (at opening, and in the chunks read since), file by file."""
        return [damage for f in self._files for damage in f.damage]

    def verify(self) -> list[Damage]:
        """Check every chunk of every file; return all the damage (empty: intact)."""
        return [damage for f in self._files for damage in f.verify()]

    def __enter__(self) -> 'BagReader':
        return self

    def __exit__(self, *exc) -> None:
        pass        # no file stays open between calls

    def topics(self) -> dict[str, str]:
        """Topic name -> message type (``pkg/msg/Type``), in recording order."""
        return {name: info.type_name for name, info in self.topic_info().items()}

    def topic_info(self) -> dict[str, TopicInfo]:
        """Topic name -> :class:`TopicInfo` (type, offered QoS YAML, type hash, count)."""
        found: dict[str, TopicInfo] = {}
        for mcap_file in self._files:
            for cid, channel in mcap_file.channels.items():
                count = mcap_file.counts.get(cid, 0)
                known = found.get(channel.topic)
                if known is not None:
                    found[channel.topic] = known._replace(
                        message_count=known.message_count + count)
                    continue
                found[channel.topic] = TopicInfo(
                    channel.topic, mcap_file.type_of(cid),
                    channel.metadata.get('offered_qos_profiles', ''),
                    channel.metadata.get('topic_type_hash', ''), count)
        return found

    def counts(self) -> dict[str, int]:
        """Messages by topic."""
        return {name: info.message_count for name, info in self.topic_info().items()}

    def count(self, topic: str | None = None) -> int:
        """Messages in the bag, or on ``topic``."""
        if topic is not None:
            return self.counts().get(topic, 0)
        return sum(sum(f.counts.values()) for f in self._files)

    @property
    def start_ns(self) -> int:
        """Log time of the first message (0 for an empty bag)."""
        times = [f.start_ns for f in self._files if sum(f.counts.values())]
        return min(times, default=0)

    @property
    def end_ns(self) -> int:
        """Log time of the last message (0 for an empty bag)."""
        times = [f.end_ns for f in self._files if sum(f.counts.values())]
        return max(times, default=0)

    @property
    def duration_ns(self) -> int:
        return self.end_ns - self.start_ns

    def messages(self, topics: Iterable[str] | str | None = None) -> Iterator[BagMessage]:
        """
        Return the messages, of ``topics`` only if given, as :class:`BagMessage`.

        In log-time order; messages with equal log times come in recording order.
        """
        chosen = {topics} if isinstance(topics, str) else (
            None if topics is None else set(topics))
        streams = [f.messages(chosen) for f in self._files]
        if len(streams) == 1:
            return streams[0]
        return heapq.merge(*streams, key=lambda m: m.log_time_ns)

    def read_topics(self, topics: Iterable[str], *, rows: Iterable[str] = (),
                    indexed: bool = True) -> dict[str, TopicData]:
        """
        Return the messages of ``topics`` read in bulk, by topic, as :class:`TopicData`.

        Where every file has its summary and chunk index (what :class:`BagWriter` writes),
        each chunk holding one of the topics is decompressed once and the topics' records
        are located through its message index; the payloads of the topics in ``rows``
        then come as blocks of one length each (``TopicData.rows``), gathered with one
        array indexing each. Otherwise (a cut file, messages outside chunks, an unknown
        compression, or ``indexed=False``) every message comes through :meth:`messages`,
        in ``TopicData.messages``. Either way, ``TopicData.messages`` are in log-time
        order, recording order among equal times.
        """
        chosen, as_rows = set(topics), set(rows)
        if indexed:
            gathered = [f.read_indexed(chosen, as_rows) for f in self._files]
            if all(found is not None for found in gathered):
                return {topic: _merged([found.get(topic, TopicData()) for found in gathered])
                        for topic in chosen}
        found = {topic: TopicData() for topic in chosen}
        for message in self.messages(chosen):
            found[message.topic].messages.append(message)
        return found


def _open_file(path: Path, salvage: bool, directory: Path) -> McapFile:
    """Open one file of a bag; a file that cannot be read is one line naming it."""
    try:
        return McapFile(path, salvage=salvage, directory=directory)
    except OSError as exc:
        raise BagError(f'{path}: cannot read ({exc.strerror or exc})') from None


def _merged(parts: list[TopicData]) -> TopicData:
    """One topic's data from the files of a bag, messages in log-time order."""
    if len(parts) == 1:
        return parts[0]
    return TopicData([block for part in parts for block in part.rows],
                     list(heapq.merge(*(part.messages for part in parts),
                                      key=lambda m: m.log_time_ns)))


def files_to_rewrite(path: str | os.PathLike, backup_suffix: str,
                     action: str) -> tuple[Path, list[Path], dict | None]:
    """
    ``(directory, mcap files, metadata)`` of a bag that ``action`` is about to rewrite.

    Refuses a path that is not a bag directory, and a bag with a file whose backup (name +
    ``backup_suffix``) exists: ``action`` (``'repair'``, ``'upgrade'``) was done before.
    """
    directory = Path(path)
    if not directory.is_dir():
        raise BagError(f'{directory}: no such bag directory' if not directory.exists()
                       else f'{directory}: {action} takes the bag directory, not a file')
    _, files, metadata = locate(directory)
    done = {'repair': 'repaired', 'upgrade': 'upgraded'}.get(action, f'{action}ed')
    for mcap_path in files:
        backup = mcap_path.with_name(mcap_path.name + backup_suffix)
        if backup.exists():
            raise BagError(f'{backup} exists: {directory} was {done} before (move the '
                           f'backup away to {action} again)')
    return directory, files, metadata


def locate(path: Path) -> tuple[Path, list[Path], dict | None]:
    """(bag directory, MCAP files, parsed metadata.yaml or None) of a bag path."""
    if not path.exists():
        raise BagError(f'{path}: no such bag directory or file')
    if path.is_file():
        return path.parent, [path], None
    metadata = None
    metadata_path = path / METADATA_FILE
    if metadata_path.is_file():
        try:
            metadata = yaml.safe_load(metadata_path.read_text(encoding='utf-8'))
        except (OSError, yaml.YAMLError, UnicodeDecodeError) as exc:
            raise BagError(f'{metadata_path}: cannot be read as YAML ({exc})') from None
        info = (metadata.get('rosbag2_bagfile_information')
                if isinstance(metadata, dict) else None)
        if not isinstance(info, dict):
            raise BagError(f'{metadata_path}: no rosbag2_bagfile_information: not a '
                           f'rosbag2 bag')
        storage = info.get('storage_identifier')
        if storage != STORAGE_IDENTIFIER:
            raise BagError(f'{path}: storage {storage!r} is not supported (only mcap)')
        files = [path / Path(p).name for p in info.get('relative_file_paths') or []]
        missing = [str(p) for p in files if not p.is_file()]
        if missing:
            raise BagError(f'{path}: {METADATA_FILE} lists missing files: '
                           f'{", ".join(missing)}')
    else:
        # A bag whose recorder was killed has no metadata.yaml yet.
        files = sorted(path.glob('*.mcap'))
    if not files:
        raise BagError(f'{path}: no MCAP file in the bag directory')
    return path, files, metadata
