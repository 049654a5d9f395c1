"""rosbag2-compatible bags (MCAP storage, CDR messages), written and read without ROS.

A bag is a directory holding ``<name>_0.mcap`` and, once closed, ``metadata.yaml``, in the
layout rosbag2 Jazzy writes (metadata version 9), so ``ros2 bag``, Foxglove, the ``mcap``
tools and the ``rosbags`` library read it. Inside the MCAP file: profile ``ros2``, one
schema per message type (encoding ``ros2msg``: the type's installed ``.msg`` text followed
by its dependencies, exactly as rosbag2 composes it), one channel per topic (message
encoding ``cdr``, channel metadata ``offered_qos_profiles`` and ``topic_type_hash``),
messages with ``log_time`` (receive time) and ``publish_time`` (send time) in integer
nanoseconds, chunked and zstd-compressed, and a Metadata record ``rosbag2`` holding the
bag's YAML, as rosbag2 writes it.

Only ``mcap`` and ``yaml`` are used here, never rclpy: the scorer and the command line read
bags on machines without ROS.

Crash safety: each completed chunk goes to the operating system at once, so a process killed
while recording loses only the chunk it was filling. Such a file has no summary and no
footer; :class:`BagReader` says so in one line and :func:`repair` rewrites a complete file
from every message of the completed chunks, keeping the original as a backup.
"""

from __future__ import annotations

import heapq
import io
import json
import os
import re
import struct
import sys
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, NamedTuple, Sequence

import yaml
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Header, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, LIBRARY_IDENTIFIER, Writer

MAGIC = b'\x89MCAP0\r\n'
PROFILE = 'ros2'
MESSAGE_ENCODING = 'cdr'
SCHEMA_ENCODING = 'ros2msg'
METADATA_FILE = 'metadata.yaml'
METADATA_VERSION = 9            # rosbag2 Jazzy
STORAGE_IDENTIFIER = 'mcap'
ROS_DISTRO = 'jazzy'
METADATA_RECORD = 'rosbag2'     # the MCAP Metadata record rosbag2 writes at close
BACKUP_SUFFIX = '.orig'
#: Small enough that a SIGKILL loses little: about 0.27 s of the 1 kHz graph (some 970 bytes a
#: step before compression).
DEFAULT_CHUNK_SIZE = 256 * 1024
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                '': CompressionType.NONE, 'none': CompressionType.NONE}
DEFINITION_SEPARATOR = '=' * 80
#: .msg field types that are not messages, as rosbag2 lists them (``wstring`` is missing
#: there: a type with a wstring field has no ros2msg definition in rosbag2 either).
PRIMITIVE_TYPES = frozenset({
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string'})
#: The first word of a .msg line, rosbag2's MSG_FIELD_TYPE_REGEX: a line whose type is
#: followed by '<=' (a bounded string) or starts with '#' names no dependency.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+', re.ASCII)
#: RMW_DURATION_INFINITE as rosbag2 writes it in offered QoS profiles.
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}
NS_PER_S = 1_000_000_000
_FOOTER_SIZE = 1 + 8 + 20       # opcode, record length, summary start / offset start / crc
_RECORD_HEAD = struct.Struct('<BQ')
_TYPE_NAME = re.compile(r'^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$')


class BagError(ValueError):
    """A bag cannot be written or read; the message is one line naming the path."""


class BagMessage(NamedTuple):
    """One recorded message: serialized CDR ``data`` and its times in nanoseconds."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


class TopicInfo(NamedTuple):
    """A topic as recorded: type, offered QoS (rosbag2 YAML), type hash, message count."""

    name: str
    type_name: str
    offered_qos_profiles: str
    type_description_hash: str
    message_count: int


# -- message definitions and type hashes -------------------------------------------------
def share_directories() -> list[Path]:
    """Where installed interfaces are looked for: ``sys.prefix/share``, then each
    ``AMENT_PREFIX_PATH`` entry's ``share``."""
    candidates = [Path(sys.prefix) / 'share']
    candidates += [Path(p) / 'share'
                   for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    seen: list[Path] = []
    for candidate in candidates:
        if candidate not in seen and candidate.is_dir():
            seen.append(candidate)
    return seen


def _split_type(type_name: str) -> tuple[str, str]:
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise BagError(f'message type {type_name!r}: expected pkg/msg/Type')
    return match.group(1), match.group(2)


def _interface_file(type_name: str, suffix: str) -> Path:
    package, name = _split_type(type_name)
    for share in share_directories():
        path = share / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    raise BagError(f'message type {type_name}: no {package}/msg/{name}{suffix} under '
                   f'{", ".join(str(s) for s in share_directories()) or "any share directory"}')


def _field_types(text: str, package: str) -> list[str]:
    """List the message types a .msg text uses, as rosbag2 finds them, sorted, each once.

    A type is named as the field writes it, ``pkg/Type`` (``Type`` alone is of ``package``),
    never ``pkg/msg/Type``; sorted as rosbag2's ``std::set`` orders them (byte order).
    """
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        base = match.group(1)
        if base not in PRIMITIVE_TYPES:
            found.add(base if '/' in base else f'{package}/{base}')
    return sorted(found)


def compose_definition(type_name: str, msg_text) -> str:
    """Compose the ``ros2msg`` text of ``type_name``, reading ``.msg`` texts with ``msg_text``.

    ``msg_text(name)`` gives the ``.msg`` text of a type; the layout is rosbag2's
    ``LocalMessageDefinitionSource::get_full_text`` (Jazzy): the type's ``.msg``
    text, then each message type it uses, recursively (depth first, each level in name
    order, each once in the whole text), as a newline, a line of 80 ``=``, a line
    ``MSG: pkg/Type`` and that type's ``.msg`` text. The dependency is named as the field
    writes it (rosbag2's tests expect ``MSG: rosbag2_test_msgdefs/BasicMsg``; Foxglove's
    parser refuses ``MSG: pkg/msg/Type``, the form of the example in rosbag2's
    ``docs/message_definition_encoding.md``, which its code never writes).
    """
    seen: set[str] = set()

    def expand(name: str) -> str:
        package, _ = _split_type(name)
        text = msg_text(name)
        for dependency in _field_types(text, package):
            if dependency not in seen:
                seen.add(dependency)
                text += f'\n{DEFINITION_SEPARATOR}\nMSG: {dependency}\n' + expand(dependency)
        return text

    return expand(type_name)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of ``type_name`` (``pkg/msg/Type``), as rosbag2 writes it.

    Composed from the installed ``.msg`` files by :func:`compose_definition`.

    Raises
    ------
    BagError
        If a ``.msg`` file is not installed in any share directory.
    """
    return compose_definition(_normalize(type_name), lambda name: _interface_file(
        name, '.msg').read_text(encoding='utf-8'))


def _normalize(type_name: str) -> str:
    package, name = _split_type(type_name)
    return f'{package}/msg/{name}'


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type hash of ``type_name`` from its installed ``.json`` type description.

    Returns '' when the description is missing (pre-Jazzy installs), as rosbag2 does.
    """
    try:
        path = _interface_file(type_name, '.json')
        described = json.loads(path.read_text(encoding='utf-8'))
    except (BagError, OSError, ValueError):
        return ''
    wanted = _normalize(type_name)
    for entry in described.get('type_hashes', []):
        if entry.get('type_name') == wanted:
            return str(entry.get('hash_string', ''))
    return ''


# -- QoS profiles as rosbag2 writes them -------------------------------------------------
def qos_profiles_yaml(profiles: Sequence[Mapping[str, Any]]) -> str:
    """The ``offered_qos_profiles`` text of a channel: a YAML list of rosbag2 profiles.

    Each profile has ``history``, ``depth``, ``reliability``, ``durability``, ``deadline``,
    ``lifespan``, ``liveliness``, ``liveliness_lease_duration`` (``{sec, nsec}``) and
    ``avoid_ros_namespace_conventions``; policies by their rmw names (``keep_last``,
    ``reliable``, ``transient_local``, ``automatic``, ...), as in metadata version 9.
    """
    return _dump_yaml([dict(p) for p in profiles])


def parse_qos_profiles(text: str) -> list[dict]:
    """The profiles of an ``offered_qos_profiles`` text ([] for an empty one)."""
    if not text or not text.strip():
        return []
    try:
        profiles = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise BagError(f'offered_qos_profiles is not valid YAML ({exc.problem})') from None
    if not isinstance(profiles, list):
        raise BagError('offered_qos_profiles is not a list of profiles')
    return profiles


def cdr_stamp_ns(data: bytes) -> int:
    """The ``builtin_interfaces/Time`` at the start of a CDR message, in nanoseconds.

    Every stamped message (``std_msgs/Header`` first) and ``rosgraph_msgs/Clock`` start
    with that Time right after the 4-byte encapsulation header; byte 1 of the header says
    the byte order (1: little endian).
    """
    if len(data) < 12:
        raise BagError(f'CDR message of {len(data)} bytes has no stamp')
    order = '<' if data[1] & 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', data, 4)
    return sec * NS_PER_S + nanosec


# -- writing ------------------------------------------------------------------------------
class _FlushingStream:
    """The file the MCAP writer writes into; every write reaches the OS at once.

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


@dataclass
class _Topic:
    channel_id: int
    type_name: str
    qos_yaml: str
    type_hash: str
    count: int = 0


@dataclass
class _FileSummary:
    """What metadata.yaml says about one MCAP file of a bag."""

    relative_path: str
    topics: dict[str, _Topic]
    start_ns: int
    end_ns: int
    message_count: int


class BagWriter:
    """Write a rosbag2 bag directory (MCAP storage, CDR messages).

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
        """A writer of one MCAP file inside an existing bag directory (for :func:`repair`)."""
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
        self._topics: dict[str, _Topic] = {}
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
        self._writer = Writer(self._stream, chunk_size=chunk_size,
                              compression=COMPRESSIONS[compression])
        self._in_memory = 0     # messages of the chunk being filled
        self._writer.start(profile=PROFILE,
                           library=f'active_suspension bag.py, {LIBRARY_IDENTIFIER}')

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
        """Register a topic: its schema (once per type) and its channel.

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
        type_name = _normalize(type_name)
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
        self._topics[name] = _Topic(channel_id, type_name, qos_profiles_yaml,
                                    type_description_hash)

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
        self._writer.add_message(known.channel_id, log_time=log_time_ns, data=bytes(data),
                                 publish_time=publish_time_ns)
        # The writer emits a chunk (this message included) when it is full.
        self._in_memory = 0 if self._stream.writes != writes else self._in_memory + 1
        known.count += 1
        self._count += 1
        if self._start_ns is None or log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        self._end_ns = max(self._end_ns, log_time_ns)

    @property
    def pending(self) -> int:
        """Messages of the chunk being filled: what a kill would lose now."""
        return self._in_memory

    def flush(self) -> None:
        """End the chunk being filled now and put it on disk (for slow topics, whose
        chunks would otherwise hold a long time of recording in memory)."""
        self._check_open()
        if self._in_memory:
            self._writer.flush()
            self._in_memory = 0

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'{self.path}: the bag is closed')

    # -- finishing -------------------------------------------------------------------------
    def _file_summary(self) -> _FileSummary:
        return _FileSummary(self.mcap_path.name, self._topics, self._start_ns or 0,
                            self._end_ns, self._count)

    def _finish_file(self, metadata: dict) -> None:
        try:
            self._writer.add_metadata(METADATA_RECORD, {
                'serialized_metadata': _dump_yaml(metadata['rosbag2_bagfile_information'])})
            self._writer.finish()
        finally:
            self._closed = True
            self._file.close()

    def close(self) -> None:
        """Finish the MCAP file (summary, footer) and write ``metadata.yaml``; idempotent."""
        if self._closed:
            return
        self.metadata = _bag_metadata([self._file_summary()])
        self._finish_file(self.metadata)
        _write_metadata_file(self.path, self.metadata)


def _bag_metadata(files: Sequence[_FileSummary]) -> dict:
    """The ``metadata.yaml`` document (rosbag2 Jazzy, version 9) of a bag's files."""
    topics: dict[str, _Topic] = {}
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


class _PlainDumper(yaml.SafeDumper):
    """Block-style YAML without anchors and aliases (the three equal QoS durations would
    otherwise be written once and referenced, which some readers do not expect)."""

    def ignore_aliases(self, data) -> bool:
        return True


def _dump_yaml(document: Any) -> str:
    return yaml.dump(document, Dumper=_PlainDumper, sort_keys=False, default_flow_style=False)


def _write_metadata_file(directory: Path, metadata: dict) -> None:
    # Through a temporary file: a kill never leaves a half-written metadata.yaml.
    target = directory / METADATA_FILE
    temporary = directory / (METADATA_FILE + '.tmp')
    temporary.write_text(_dump_yaml(metadata), encoding='utf-8')
    os.replace(temporary, target)


# -- scanning an MCAP file record by record ----------------------------------------------
@dataclass
class _Scan:
    """Everything a sequential read of one MCAP file found, up to the first damage."""

    path: Path
    size: int
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    good_end: int = 0               # byte offset just past the last complete record
    complete: bool = False          # footer and closing magic present
    damage: str | None = None

    def truncation(self, directory: Path) -> str:
        """The one line saying what the cut file holds and what to do."""
        return (f'{self.path}: {self.damage}: truncated after {len(self.messages)} '
                f'messages; run suspension bag repair {directory}')


def _scan(path: Path) -> _Scan:
    """Read ``path`` record by record; stop at the footer or at the first damage.

    Messages count only once their record (a chunk, for chunked files) is complete and
    decodes: a chunk cut by a kill is dropped whole.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BagError(f'{path}: cannot read ({exc.strerror})') from None
    scan = _Scan(path, len(data))
    if data[:len(MAGIC)] != MAGIC[:len(data)]:
        raise BagError(f'{path}: not an MCAP file (no MCAP magic)')
    if len(data) < len(MAGIC):
        scan.damage = f'cut at byte {len(data)}, inside the MCAP magic'
        return scan
    position = scan.good_end = len(MAGIC)
    while True:
        if position + _RECORD_HEAD.size > len(data):
            scan.damage = ('no footer, the writer did not finish' if position == len(data)
                           else f'cut at byte {len(data)} inside a record')
            return scan
        opcode, length = _RECORD_HEAD.unpack_from(data, position)
        end = position + _RECORD_HEAD.size + length
        if end > len(data):
            scan.damage = f'cut at byte {len(data)} inside a record'
            return scan
        body = ReadDataStream(io.BytesIO(data[position + _RECORD_HEAD.size:end]))
        if scan.header is None and opcode != Opcode.HEADER:
            raise BagError(f'{path}: not an MCAP file (first record is not a header)')
        try:
            footer = _take_record(scan, opcode, length, body)
        except Exception as exc:   # noqa: BLE001 - any failure to decode is damage here
            reason = ' '.join(str(exc).split()) or type(exc).__name__
            scan.damage = f'record at byte {position} does not decode ({reason})'
            return scan
        position = scan.good_end = end
        if footer is not None:
            if data[end:end + len(MAGIC)] != MAGIC:
                scan.damage = 'footer without the closing MCAP magic'
                return scan
            scan.complete = True
            return scan


def _take_record(scan: _Scan, opcode: int, length: int,
                 body: ReadDataStream) -> Footer | None:
    if opcode == Opcode.HEADER:
        scan.header = Header.read(body)
    elif opcode == Opcode.CHUNK:
        # All of a chunk's records or none: the chunk is decoded (and its CRC checked)
        # before any of them is kept.
        records = breakup_chunk(Chunk.read(body), validate_crc=True)
        for record in records:
            _keep(scan, record)
    elif opcode == Opcode.SCHEMA:
        _keep(scan, Schema.read(body))
    elif opcode == Opcode.CHANNEL:
        _keep(scan, Channel.read(body))
    elif opcode == Opcode.MESSAGE:
        _keep(scan, Message.read(body, length))
    elif opcode == Opcode.FOOTER:
        return Footer.read(body)
    return None


def _keep(scan: _Scan, record) -> None:
    if isinstance(record, Schema):
        scan.schemas[record.id] = record
    elif isinstance(record, Channel):
        scan.channels[record.id] = record
    elif isinstance(record, Message):
        scan.messages.append(record)


# -- reading ------------------------------------------------------------------------------
class _McapFile:
    """One MCAP file of a bag: channels, counts and messages, via its summary if it has one."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.size = path.stat().st_size
        self.scan: _Scan | None = None
        summary = self._read_summary()
        if summary is None:
            self.scan = _scan(path)
            header = self.scan.header
            schemas, channels = self.scan.schemas, self.scan.channels
            self.counts = {cid: 0 for cid in channels}
            for message in self.scan.messages:
                self.counts[message.channel_id] = self.counts.get(message.channel_id, 0) + 1
            times = [m.log_time for m in self.scan.messages]
            self.start_ns, self.end_ns = (min(times), max(times)) if times else (0, 0)
            self.has_summary = False
        else:
            header, schemas, channels, statistics = summary
            self.counts = {cid: statistics.channel_message_counts.get(cid, 0)
                           for cid in channels}
            self.start_ns = statistics.message_start_time
            self.end_ns = statistics.message_end_time
            self.has_summary = True
        self._check_ros2(header, schemas, channels)
        self.schemas, self.channels = schemas, channels

    @property
    def truncated(self) -> bool:
        return self.scan is not None and not self.scan.complete

    def _read_summary(self):
        """(header, schemas, channels, statistics) from the summary section, or None."""
        with open(self.path, 'rb') as stream:
            head = stream.read(len(MAGIC))
            if head != MAGIC or self.size < 2 * len(MAGIC) + _FOOTER_SIZE:
                return None
            stream.seek(-(len(MAGIC) + _FOOTER_SIZE), io.SEEK_END)
            tail = stream.read()
            if tail[-len(MAGIC):] != MAGIC or tail[0] != Opcode.FOOTER:
                return None
            try:
                stream.seek(0)
                reader = make_reader(stream)
                summary = reader.get_summary()
                if summary is None or summary.statistics is None:
                    return None
                header = reader.get_header()
            except Exception:   # noqa: BLE001 - a summary that does not decode: scan
                return None
        return header, summary.schemas, summary.channels, summary.statistics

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

    def messages(self, topics: set[str] | None) -> Iterator[BagMessage]:
        """This file's messages in log-time order (file order among equal times)."""
        def wanted(channel: Channel) -> bool:
            return topics is None or channel.topic in topics

        if self.scan is not None:
            chosen = [m for m in self.scan.messages if wanted(self.channels[m.channel_id])]
            chosen.sort(key=lambda m: m.log_time)          # stable: file order kept
            for m in chosen:
                channel = self.channels[m.channel_id]
                yield BagMessage(channel.topic, self.type_of(m.channel_id), m.log_time,
                                 m.publish_time, m.data)
            return
        with open(self.path, 'rb') as stream:
            reader = make_reader(stream)
            names = None if topics is None else sorted(topics)
            for schema, channel, m in reader.iter_messages(topics=names, log_time_order=True):
                yield BagMessage(channel.topic, schema.name, m.log_time, m.publish_time,
                                 m.data)


class BagReader:
    """Read a rosbag2 bag directory (or one ``.mcap`` file) written with MCAP storage.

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
        rosbag2 (``ros2`` profile, ``cdr`` channels) bag, or a truncated file.

    A bag is never modified by reading it.
    """

    def __init__(self, path: str | os.PathLike, *, allow_truncated: bool = False) -> None:
        self.path = Path(path)
        self.directory, self.files, self.metadata = _locate(self.path)
        self._files = [_McapFile(p) for p in self.files]
        cut = [f.scan for f in self._files if f.truncated]
        self.truncation = None
        if cut:
            self.truncation = cut[0].truncation(self.directory)
            if not allow_truncated:
                raise BagError(self.truncation)
        self.summary_present = all(f.has_summary for f in self._files)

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
        """The messages (of ``topics`` only, if given) as :class:`BagMessage`, in log-time
        order; messages with equal log times come in recording order."""
        chosen = {topics} if isinstance(topics, str) else (
            None if topics is None else set(topics))
        streams = [f.messages(chosen) for f in self._files]
        if len(streams) == 1:
            return streams[0]
        return heapq.merge(*streams, key=lambda m: m.log_time_ns)


def _locate(path: Path) -> tuple[Path, list[Path], dict | None]:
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


# -- repair -------------------------------------------------------------------------------
@dataclass
class RepairReport:
    """What :func:`repair` did.

    ``kept`` holds the messages of the repaired bag by topic; ``repaired`` the
    (file, backup) pairs rewritten; ``dropped_bytes`` what followed the last complete
    record in the originals (the unfinished chunk); ``end_ns`` the last kept log time.
    """

    path: Path
    kept: dict[str, int]
    repaired: list[tuple[Path, Path]]
    dropped_bytes: int = 0
    end_ns: int = 0
    wrote_metadata: bool = False

    @property
    def message_count(self) -> int:
        return sum(self.kept.values())

    def lines(self) -> list[str]:
        """The report in one or two lines."""
        per_topic = ', '.join(f'{name} {count}' for name, count in self.kept.items())
        if not self.repaired:
            what = 'wrote metadata.yaml' if self.wrote_metadata else 'nothing to repair'
            return [f'{self.path}: intact, {self.message_count} messages; {what}']
        backups = ', '.join(b.name for _, b in self.repaired)
        cut = f', dropped {self.dropped_bytes} bytes of a cut record' if self.dropped_bytes else ''
        return [f'repaired {self.path}: kept {self.message_count} messages of completed '
                f'chunks up to log time {self.end_ns / NS_PER_S:.3f} s{cut}; original kept '
                f'as {backups}',
                f'kept per topic: {per_topic or "none"}']


def repair(path: str | os.PathLike) -> RepairReport:
    """Make a bag cut short by a killed recorder complete again.

    Every truncated MCAP file of the bag directory ``path`` is rewritten, complete with
    summary and footer, from every message of its completed chunks; the original is kept
    as ``<file>.mcap.orig``. ``metadata.yaml`` is rewritten from the files' contents.
    An intact bag is left alone (a missing ``metadata.yaml`` is written).

    Raises
    ------
    BagError
        If ``path`` is not a bag directory, a file is not a rosbag2 MCAP file, or a backup
        exists already (the bag was repaired before: move the backup away to repair again).
    """
    directory = Path(path)
    if not directory.is_dir():
        raise BagError(f'{directory}: no such bag directory' if not directory.exists()
                       else f'{directory}: repair takes the bag directory, not a file')
    _, files, metadata = _locate(directory)
    for mcap_path in files:
        backup = mcap_path.with_name(mcap_path.name + BACKUP_SUFFIX)
        if backup.exists():
            raise BagError(f'{backup} exists: {directory} was repaired before (move the '
                           f'backup away to repair again)')
    opened = [_McapFile(p) for p in files]
    report = RepairReport(directory, {}, [])
    summaries = []
    for mcap_file in opened:
        if mcap_file.truncated:
            report.dropped_bytes += mcap_file.size - mcap_file.scan.good_end
            summaries.append(_rewrite(directory, mcap_file, report))
        else:
            summaries.append(_summary_of(mcap_file))
    for summary in summaries:
        for name, topic in summary.topics.items():
            report.kept[name] = report.kept.get(name, 0) + topic.count
    report.end_ns = max((s.end_ns for s in summaries if s.message_count), default=0)
    if report.repaired or metadata is None:
        _write_metadata_file(directory, _bag_metadata(summaries))
        report.wrote_metadata = True
    return report


def _summary_of(mcap_file: _McapFile) -> _FileSummary:
    topics = {}
    for cid, channel in mcap_file.channels.items():
        topics[channel.topic] = _Topic(cid, mcap_file.type_of(cid),
                                       channel.metadata.get('offered_qos_profiles', ''),
                                       channel.metadata.get('topic_type_hash', ''),
                                       mcap_file.counts.get(cid, 0))
    return _FileSummary(mcap_file.path.name, topics, mcap_file.start_ns, mcap_file.end_ns,
                        sum(mcap_file.counts.values()))


def _rewrite(directory: Path, mcap_file: _McapFile, report: RepairReport) -> _FileSummary:
    """Write the recovered messages to a new file, then swap it in, original to backup."""
    original = mcap_file.path
    backup = original.with_name(original.name + BACKUP_SUFFIX)
    temporary = original.with_name(original.name + '.repairing')
    temporary.unlink(missing_ok=True)
    writer = BagWriter._into_file(directory, temporary)
    try:
        for cid, channel in mcap_file.channels.items():
            schema = mcap_file.schemas[channel.schema_id]
            writer.add_topic(channel.topic, schema.name,
                             channel.metadata.get('offered_qos_profiles', ''),
                             type_description_hash=channel.metadata.get('topic_type_hash', ''),
                             definition=schema.data.decode('utf-8'))
        for m in mcap_file.scan.messages:
            writer.write(mcap_file.channels[m.channel_id].topic, m.data, m.log_time,
                         m.publish_time)
        summary = writer._file_summary()
        summary.relative_path = original.name
        writer._finish_file(_bag_metadata([summary]))
    except BaseException:
        writer._file.close()
        temporary.unlink(missing_ok=True)
        raise
    os.replace(original, backup)
    os.replace(temporary, original)
    report.repaired.append((original, backup))
    return summary
