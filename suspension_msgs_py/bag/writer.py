"""
Writing a rosbag2 bag directory: the MCAP file and ``metadata.yaml``.

Crash safety: each completed chunk goes to the operating system at once, so a process killed
while recording loses only the chunk it was filling. A full disk (or a file-size limit) is
the same: the first write that fails ends the bag where it is, with every complete chunk
kept (:class:`BagFullError` says so in one line), for :func:`~.repair.repair` to finish.
"""

from __future__ import annotations

from contextlib import suppress
from dataclasses import dataclass
import os
from pathlib import Path
import shutil
from typing import Sequence

from mcap.writer import LIBRARY_IDENTIFIER, Writer
from suspension_msgs_py.bag.layout import (BagError, COMPRESSIONS, DEFAULT_CHUNK_SIZE,
                                           MESSAGE_ENCODING, METADATA_FILE, METADATA_RECORD,
                                           METADATA_VERSION, PROFILE, ROS_DISTRO, SCHEMA_ENCODING,
                                           STORAGE_IDENTIFIER)
from suspension_msgs_py.bag.msgdefs import message_definition, normalize_type, type_hash
from suspension_msgs_py.bag.qos_yaml import dump_yaml, parse_qos_profiles


class _FlushingStream:
    """
    The file the MCAP writer writes into; every write reaches the OS at once.

    In chunked mode the writer writes only when a chunk is complete (the chunk record, then
    its message indexes) and at start and finish, so flushing each write puts every
    finished chunk on disk while the chunk being filled stays in memory: a SIGKILL loses
    that chunk only. No fsync: surviving a process kill, not a power cut, is the goal.
    """

    def __init__(self, file) -> None:
        self._file = file
        self.writes = 0     # how many times data went to the OS (once or twice a chunk)

    def write(self, data) -> int:
        written = self._file.write(data)
        if data:
            self._file.flush()
            self.writes += 1
        return written

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        self._file.close()


class BagFullError(BagError):
    """A write failed (disk full, file too large); the bag keeps its complete chunks."""


def _bytes_text(count: int) -> str:
    for unit in ('bytes', 'kB', 'MB', 'GB'):
        if count < 1000 or unit == 'GB':
            return f'{count:.0f} {unit}' if unit == 'bytes' else f'{count:.1f} {unit}'
        count /= 1000
    return f'{count} bytes'


@dataclass
class RecordedTopic:
    """One topic of an MCAP file: its channel, type, offered QoS, type hash and count."""

    channel_id: int
    type_name: str
    qos_yaml: str
    type_hash: str
    count: int = 0


@dataclass
class FileSummary:
    """What metadata.yaml says about one MCAP file of a bag."""

    relative_path: str
    topics: dict[str, RecordedTopic]
    start_ns: int
    end_ns: int
    message_count: int


class BagWriter:
    """
    Write a rosbag2 bag directory (MCAP storage, CDR messages).

    Parameters
    ----------
    path : path-like
        The bag directory; it must not exist yet. The messages go to
        ``path/<basename>_0.mcap``, and ``path/metadata.yaml`` is written by :meth:`close`.
    chunk_size : int
        Uncompressed bytes per MCAP chunk. Every completed chunk is flushed to the OS, so
        a killed process loses at most this much.
    compression : str
        Chunk compression: ``'zstd'`` (default), ``'lz4'`` or ``''``.

    Examples
    --------
    >>> with BagWriter('bags/run') as bag:                      # doctest: +SKIP
    ...     bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock', qos_yaml)
    ...     bag.write('/clock', cdr_bytes, log_time_ns=0, publish_time_ns=0)

    """

    def __init__(self, path: str | os.PathLike, *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = 'zstd') -> None:
        directory = Path(path)
        if directory.exists():
            raise BagError(f'{directory}: already exists (a bag is written into a new '
                           f'directory)')
        try:
            directory.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f'{directory}: cannot create the bag directory '
                           f'({exc.strerror})') from None
        self._open(directory, directory / f'{directory.name}_0.mcap', chunk_size,
                   compression)

    @classmethod
    def _into_file(cls, directory: Path, mcap_path: Path, chunk_size: int = DEFAULT_CHUNK_SIZE,
                   compression: str = 'zstd') -> 'BagWriter':
        """Return a writer of one MCAP file in an existing bag directory (for :func:`repair`)."""
        writer = cls.__new__(cls)
        writer._open(directory, mcap_path, chunk_size, compression)
        return writer

    def _open(self, directory: Path, mcap_path: Path, chunk_size: int,
              compression: str) -> None:
        if not isinstance(chunk_size, int) or chunk_size < 1:
            raise BagError(f'chunk_size: must be a positive number of bytes (got '
                           f'{chunk_size!r})')
        if compression not in COMPRESSIONS:
            raise BagError(f'compression: must be one of zstd, lz4 or "" (got '
                           f'{compression!r})')
        self.path = directory
        self.mcap_path = mcap_path
        self.metadata: dict | None = None
        self._topics: dict[str, RecordedTopic] = {}
        self._schemas: dict[str, int] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._count = 0
        self._closed = False
        try:
            self._file = open(mcap_path, 'xb')
        except OSError as exc:
            raise BagError(f'{mcap_path}: cannot create ({exc.strerror})') from None
        self._stream = _FlushingStream(self._file)
        # The data section's CRC too (the MCAP library leaves it out by default): readers
        # then find damage outside the chunks' own CRCs, in a message index for instance.
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=COMPRESSIONS[compression], enable_data_crcs=True)
        self._in_memory = 0     # messages of the chunk being filled
        self._kept = 0          # messages in complete chunks on disk
        self._kept_end_ns = 0   # the latest log time among them
        self.failure: BagFullError | None = None
        try:
            self._writer.start(profile=PROFILE,
                               library=f'active_suspension suspension_msgs_py.bag, '
                                       f'{LIBRARY_IDENTIFIER}')
        except OSError as exc:
            with suppress(OSError):
                self._file.close()
            raise BagError(f'{mcap_path}: cannot write ({exc.strerror})') from None

    # -- context manager -------------------------------------------------------------------
    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        # Closed on errors too: what was recorded before is worth a finished file.
        self.close()

    # -- recording -------------------------------------------------------------------------
    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def message_count(self) -> int:
        return self._count

    def counts(self) -> dict[str, int]:
        """Messages written so far, by topic."""
        return {name: topic.count for name, topic in self._topics.items()}

    def add_topic(self, name: str, type_name: str, qos_profiles_yaml: str = '', *,
                  type_description_hash: str | None = None,
                  definition: str | None = None) -> None:
        """
        Register a topic: its schema (once per type) and its channel.

        Parameters
        ----------
        name : str
            Topic name, e.g. ``'/suspension/state'``.
        type_name : str
            ``pkg/msg/Type``.
        qos_profiles_yaml : str
            The offered QoS profiles, see :func:`qos_profiles_yaml`.
        type_description_hash, definition : str, optional
            The RIHS01 hash and the ``ros2msg`` schema text; by default
            :func:`type_hash` and :func:`message_definition` of the installed type (given,
            they let a bag be copied as recorded).

        Re-adding a topic with the same type and QoS does nothing; anything else raises
        :class:`BagError`.

        """
        self._check_open()
        type_name = normalize_type(type_name)
        if type_description_hash is None:
            type_description_hash = type_hash(type_name)
        known = self._topics.get(name)
        if known is not None:
            if (known.type_name, known.qos_yaml) == (type_name, qos_profiles_yaml):
                return
            raise BagError(f'topic {name}: already added as {known.type_name} with other QoS')
        if type_name not in self._schemas:
            text = message_definition(type_name) if definition is None else definition
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=SCHEMA_ENCODING, data=text.encode('utf-8'))
        channel_id = self._writer.register_channel(
            topic=name, message_encoding=MESSAGE_ENCODING, schema_id=self._schemas[type_name],
            metadata={'offered_qos_profiles': qos_profiles_yaml,
                      'topic_type_hash': type_description_hash})
        self._topics[name] = RecordedTopic(channel_id, type_name, qos_profiles_yaml,
                                           type_description_hash)

    def add_attachment(self, name: str, data: bytes, media_type: str,
                       log_time_ns: int = 0) -> None:
        """
        Attach a file to the bag (an MCAP attachment): on disk at once, outside any chunk.

        For what a reader needs beside the messages, the run's configuration above all; it
        survives a kill or a full disk as the complete chunks do.
        """
        self._check_open()
        try:
            self._writer.add_attachment(create_time=0, log_time=int(log_time_ns), name=name,
                                        media_type=media_type, data=bytes(data))
        except OSError as exc:
            raise self._fail(exc) from None

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        """Append one serialized (CDR) message; times are integer nanoseconds (>= 0)."""
        self._check_open()
        known = self._topics.get(topic)
        if known is None:
            raise BagError(f'topic {topic}: not added to the bag (add_topic first)')
        log_time_ns, publish_time_ns = int(log_time_ns), int(publish_time_ns)
        if log_time_ns < 0 or publish_time_ns < 0:
            raise BagError(f'topic {topic}: negative time ({log_time_ns}, {publish_time_ns})')
        writes = self._stream.writes
        try:
            self._writer.add_message(known.channel_id, log_time=log_time_ns, data=bytes(data),
                                     publish_time=publish_time_ns)
        except OSError as exc:
            # The chunk (this message included) may have reached the disk before its
            # message index failed: then its messages are kept.
            if self._stream.writes != writes:
                self._count_message(known, log_time_ns)
                self._chunk_written()
            raise self._fail(exc) from None
        self._count_message(known, log_time_ns)
        # The writer emits a chunk (this message included) when it is full.
        if self._stream.writes != writes:
            self._chunk_written()
        else:
            self._in_memory += 1

    def _count_message(self, known: RecordedTopic, log_time_ns: int) -> None:
        known.count += 1
        self._count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        self._end_ns = max(self._end_ns, log_time_ns)

    def _chunk_written(self) -> None:
        self._in_memory = 0
        self._kept, self._kept_end_ns = self._count, self._end_ns

    def _fail(self, exc: OSError) -> BagFullError:
        """
        End the bag after a failed write: the file closed as it is, no metadata.yaml.

        What reached the disk is every complete chunk and perhaps part of the next; a
        reader stops before that part and ``bag repair`` rewrites the rest.
        """
        self._closed = True
        with suppress(OSError):     # the buffer's rest cannot be written either
            self._file.close()
        try:
            free = _bytes_text(shutil.disk_usage(self.path).free) + ' free on its device'
        except OSError:
            free = 'free space unknown'
        self.failure = BagFullError(
            f'{self.path}: cannot write ({exc.strerror or exc}); recording stopped. The bag '
            f'keeps the {self._kept} messages of its complete chunks, up to log time '
            f'{self._kept_end_ns / 1e9:.3f} s ({_bytes_text(self._file_size())} on disk, '
            f'{free}); run suspension bag repair {self.path}')
        return self.failure

    def _file_size(self) -> int:
        try:
            return self.mcap_path.stat().st_size
        except OSError:
            return 0

    @property
    def kept(self) -> int:
        """Messages in complete chunks on disk: what a kill or a full disk leaves."""
        return self._kept

    @property
    def pending(self) -> int:
        """Messages of the chunk being filled: what a kill would lose now."""
        return self._in_memory

    def flush(self) -> None:
        """
        End the chunk being filled now and put it on disk.

        For slow topics, whose chunks would otherwise hold a long time of recording in
        memory.
        """
        self._check_open()
        if self._in_memory:
            writes = self._stream.writes
            try:
                self._writer.flush()
            except OSError as exc:
                if self._stream.writes != writes:   # the chunk is out, its index is not
                    self._chunk_written()
                raise self._fail(exc) from None
            self._chunk_written()

    def _check_open(self) -> None:
        if self.failure is not None:
            raise self.failure
        if self._closed:
            raise BagError(f'{self.path}: the bag is closed')

    # -- finishing -------------------------------------------------------------------------
    def _file_summary(self) -> FileSummary:
        return FileSummary(self.mcap_path.name, self._topics, self._start_ns or 0,
                           self._end_ns, self._count)

    def _finish_file(self, metadata: dict) -> None:
        try:
            self._writer.add_metadata(METADATA_RECORD, {
                'serialized_metadata': dump_yaml(metadata['rosbag2_bagfile_information'])})
            self._writer.finish()
        finally:
            self._closed = True
            self._file.close()

    def close(self) -> None:
        """
        Finish the MCAP file (summary, footer) and write ``metadata.yaml``; idempotent.

        Raises :class:`BagFullError` when the disk has no room for the end of the file (the
        bag then stays as after a kill: complete chunks, no summary, no metadata.yaml).
        """
        if self._closed:
            return
        # The last chunk first, on its own: its messages count as kept once it is written.
        self.flush()
        metadata = bag_metadata([self._file_summary()])
        try:
            self._finish_file(metadata)
        except OSError as exc:
            raise self._fail(exc) from None
        self.metadata = metadata
        try:
            write_metadata_file(self.path, self.metadata)
        except OSError as exc:
            raise self._fail(exc) from None


def bag_metadata(files: Sequence[FileSummary]) -> dict:
    """Return the ``metadata.yaml`` document (rosbag2 Jazzy, version 9) of a bag's files."""
    topics: dict[str, RecordedTopic] = {}
    counts: dict[str, int] = {}
    for summary in files:
        for name, topic in summary.topics.items():
            topics.setdefault(name, topic)
            counts[name] = counts.get(name, 0) + topic.count
    recorded = [f for f in files if f.message_count]
    start = min((f.start_ns for f in recorded), default=0)
    end = max((f.end_ns for f in recorded), default=0)
    info = {
        'version': METADATA_VERSION,
        'storage_identifier': STORAGE_IDENTIFIER,
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f.message_count for f in files),
        'topics_with_message_count': [
            {'topic_metadata': {
                'name': name, 'type': topic.type_name, 'serialization_format': MESSAGE_ENCODING,
                'offered_qos_profiles': parse_qos_profiles(topic.qos_yaml),
                'type_description_hash': topic.type_hash},
             'message_count': counts[name]}
            for name, topic in topics.items()],
        'compression_format': '',       # chunk compression is the storage's business
        'compression_mode': '',
        'relative_file_paths': [f.relative_path for f in files],
        'files': [{'path': f.relative_path,
                   'starting_time': {'nanoseconds_since_epoch': f.start_ns},
                   'duration': {'nanoseconds': f.end_ns - f.start_ns},
                   'message_count': f.message_count} for f in files],
        'custom_data': None,
        'ros_distro': ROS_DISTRO,
    }
    return {'rosbag2_bagfile_information': info}


def write_metadata_file(directory: Path, metadata: dict) -> None:
    """
    Write ``metadata.yaml`` into ``directory``.

    Through a temporary file: a kill never leaves a half-written metadata.yaml.
    """
    target = directory / METADATA_FILE
    temporary = directory / (METADATA_FILE + '.tmp')
    temporary.write_text(dump_yaml(metadata), encoding='utf-8')
    os.replace(temporary, target)
