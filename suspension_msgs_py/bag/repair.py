"""
Repairing a bag cut short by a killed recorder, or damaged in the middle.

A cut file has no summary and no footer; a damaged one has chunks that fail their checks
(:mod:`~suspension_msgs_py.bag.integrity`). :func:`repair` rewrites a complete file, with a
fresh summary, from every message of its intact chunks, keeping the original as a backup,
and says what it dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path

from suspension_msgs_py.bag.attachments import file_attachments
from suspension_msgs_py.bag.integrity import Damage
from suspension_msgs_py.bag.layout import BACKUP_SUFFIX
from suspension_msgs_py.bag.mcapfile import McapFile
from suspension_msgs_py.bag.reader import files_to_rewrite
from suspension_msgs_py.bag.writer import (bag_metadata, BagWriter, FileSummary, RecordedTopic,
                                           write_metadata_file)
from suspension_msgs_py.timebase import NS_PER_S


@dataclass
class RepairReport:
    """
    What :func:`repair` did.

    ``kept`` holds the messages of the repaired bag by topic; ``repaired`` the
    (file, backup) pairs rewritten; ``dropped_bytes`` what followed the last complete
    record in the originals (the unfinished chunk) and the bytes of damaged parts;
    ``end_ns`` the last kept log time; ``dropped`` the damaged parts left out.
    """

    path: Path
    kept: dict[str, int]
    repaired: list[tuple[Path, Path]]
    dropped_bytes: int = 0
    end_ns: int = 0
    wrote_metadata: bool = False
    dropped: list[Damage] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        return sum(self.kept.values())

    def lines(self) -> list[str]:
        """Return the report: one or two lines, and one per damaged part dropped."""
        per_topic = ', '.join(f'{name} {count}' for name, count in self.kept.items())
        if not self.repaired:
            what = 'wrote metadata.yaml' if self.wrote_metadata else 'nothing to repair'
            return [f'{self.path}: intact, {self.message_count} messages; {what}']
        backups = ', '.join(b.name for _, b in self.repaired)
        what = 'a cut record' if not self.dropped else (
            f'{len(self.dropped)} damaged part(s) and any cut record')
        cut = f', dropped {self.dropped_bytes} bytes of {what}' if self.dropped_bytes else ''
        return [f'repaired {self.path}: kept {self.message_count} messages of intact '
                f'chunks up to log time {self.end_ns / NS_PER_S:.3f} s{cut}; original kept '
                f'as {backups}',
                f'kept per topic: {per_topic or "none"}',
                *(f'dropped: {damage.describe()}' for damage in self.dropped)]


def repair(path: str | os.PathLike) -> RepairReport:
    """
    Make a bag cut short by a killed recorder, or damaged in the middle, complete again.

    Every truncated or damaged MCAP file of the bag directory ``path`` (every chunk is
    checked) is rewritten, complete with a fresh summary and footer, from every message of
    its intact chunks; the original is kept as ``<file>.mcap.orig``, and the report lists
    each damaged part dropped. ``metadata.yaml`` is rewritten from the files' contents.
    An intact bag is left alone (a missing ``metadata.yaml`` is written).

    Raises
    ------
    BagError
        If ``path`` is not a bag directory, a file is not a rosbag2 MCAP file, or a backup
        exists already (the bag was repaired before: move the backup away to repair again).

    """
    directory, files, metadata = files_to_rewrite(path, BACKUP_SUFFIX, 'repair')
    opened = [McapFile(p, salvage=True, directory=directory) for p in files]
    report = RepairReport(directory, {}, [])
    summaries = []
    for mcap_file in opened:
        damage = mcap_file.verify()
        if mcap_file.truncated or damage:
            if mcap_file.truncated:
                report.dropped_bytes += mcap_file.size - mcap_file.scan.good_end
            report.dropped_bytes += sum(d.lost_bytes for d in damage)
            report.dropped.extend(damage)
            summaries.append(_rewrite(directory, mcap_file, report))
        else:
            summaries.append(_summary_of(mcap_file))
    for summary in summaries:
        for name, topic in summary.topics.items():
            report.kept[name] = report.kept.get(name, 0) + topic.count
    report.end_ns = max((s.end_ns for s in summaries if s.message_count), default=0)
    if report.repaired or metadata is None:
        write_metadata_file(directory, bag_metadata(summaries))
        report.wrote_metadata = True
    return report


def _summary_of(mcap_file: McapFile) -> FileSummary:
    topics = {}
    for cid, channel in mcap_file.channels.items():
        topics[channel.topic] = RecordedTopic(
            cid, mcap_file.type_of(cid), channel.metadata.get('offered_qos_profiles', ''),
            channel.metadata.get('topic_type_hash', ''), mcap_file.counts.get(cid, 0))
    return FileSummary(mcap_file.path.name, topics, mcap_file.start_ns, mcap_file.end_ns,
                       sum(mcap_file.counts.values()))


def _rewrite(directory: Path, mcap_file: McapFile, report: RepairReport) -> FileSummary:
    """Write the recovered messages to a new file, then swap it in, original to backup."""
    original = mcap_file.path
    backup = original.with_name(original.name + BACKUP_SUFFIX)
    temporary = original.with_name(original.name + '.repairing')
    temporary.unlink(missing_ok=True)
    writer = BagWriter._into_file(directory, temporary)
    try:
        for found in file_attachments(original):     # the run's configuration, kept
            writer.add_attachment(found.name, found.data, found.media_type, found.log_time)
        for cid, channel in mcap_file.channels.items():
            schema = mcap_file.schemas[channel.schema_id]
            writer.add_topic(channel.topic, schema.name,
                             channel.metadata.get('offered_qos_profiles', ''),
                             type_description_hash=channel.metadata.get('topic_type_hash', ''),
                             definition=schema.data.decode('utf-8'))
        if mcap_file.scan is not None:
            for m in mcap_file.scan.messages:
                writer.write(mcap_file.channels[m.channel_id].topic, m.data, m.log_time,
                             m.publish_time)
        else:           # every message of the intact chunks, in log-time order
            for m in mcap_file.messages(None):
                writer.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
        summary = writer._file_summary()
        summary.relative_path = original.name
        writer._finish_file(bag_metadata([summary]))
    except BaseException:
        writer._file.close()
        temporary.unlink(missing_ok=True)
        raise
    os.replace(original, backup)
    os.replace(temporary, original)
    report.repaired.append((original, backup))
    return summary
