"""
Reading a rosbag2 bag directory (or one ``.mcap`` file) written with MCAP storage.

Each file through :class:`~suspension_msgs_py.bag.mcapfile.McapFile`: through its summary
if it has one, else record by record; many messages of a few topics in bulk through the
chunks' message indexes; every chunk checked, and damage refused in one line or, when
salvaging, skipped and listed.
"""

from __future__ import annotations

import heapq
import os
from pathlib import Path
from typing import Iterable, Iterator

from suspension_msgs_py.bag.chunks import TopicData
from suspension_msgs_py.bag.integrity import Damage
from suspension_msgs_py.bag.layout import (BagError, BagMessage, METADATA_FILE,
                                           STORAGE_IDENTIFIER, TopicInfo)
from suspension_msgs_py.bag.mcapfile import McapFile
import yaml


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

    def iter_topics(self, topics: Iterable[str], *,
                    rows: Iterable[str] = ()) -> Iterator[dict[str, TopicData]]:
        """
        Yield the messages of ``topics`` chunk by chunk: topic -> that chunk's TopicData.

        As :meth:`read_topics` reads them through the chunks' message indexes, file after
        file, one chunk in memory at a time (its messages in log-time order; chunks in file
        order, which a recorder writes in time order). Raises
        :class:`~suspension_msgs_py.bag.chunks.Unindexed` (possibly after yielding some
        chunks) for a bag that :meth:`read_topics` would read message by message.
        """
        chosen, as_rows = set(topics), set(rows)
        for mcap_file in self._files:
            yield from mcap_file.iter_indexed(chosen, as_rows)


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
