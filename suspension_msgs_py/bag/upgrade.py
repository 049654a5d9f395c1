"""
Upgrade the schemas of a recorded bag to the text rosbag2 writes; messages stay as they are.

Bags written before the writer followed rosbag2's ``LocalMessageDefinitionSource`` name each
dependency of a schema ``MSG: pkg/msg/Type``; rosbag2 writes ``MSG: pkg/Type``, and
Foxglove's parser refuses the first form, so such a bag does not decode in Foxglove.
:func:`upgrade` rewrites each MCAP file of such a bag with every schema recomposed by
rosbag2's rules (:func:`suspension_msgs_py.bag.compose_definition`) from the definitions
the schema itself carries, not from the interfaces installed now: a bag recorded with other
interface versions keeps its own definitions. Channels (topic, QoS, type hash) and every
message (bytes, log and publish times, file order) are copied unchanged; the new file is
read back and compared message by message before it replaces the original, which is kept
as ``<file>.mcap.pre-upgrade``. ``metadata.yaml`` needs no change (types, counts and times
are the same) and is left alone.

Plain Python: no rclpy, like :mod:`suspension_msgs_py.bag`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path

from suspension_msgs_py.bag.attachments import file_attachments
from suspension_msgs_py.bag.layout import BagError, SCHEMA_ENCODING
from suspension_msgs_py.bag.mcapfile import McapFile
from suspension_msgs_py.bag.msgdefs import _split_type, compose_definition, DEFINITION_SEPARATOR
from suspension_msgs_py.bag.reader import files_to_rewrite
from suspension_msgs_py.bag.scan import scan_file
from suspension_msgs_py.bag.writer import bag_metadata, BagWriter

UPGRADE_BACKUP_SUFFIX = '.pre-upgrade'
_SECTION = f'\n{DEFINITION_SEPARATOR}\n'
_MSG_PREFIX = 'MSG: '


def _key(type_name: str) -> tuple[str, str]:
    """One key for ``pkg/Type`` and ``pkg/msg/Type``."""
    return _split_type(type_name)


def definition_sections(type_name: str, text: str) -> dict[tuple[str, str], str]:
    """
    Split a ``ros2msg`` schema into the ``.msg`` text of each type, by (package, type).

    ``text`` is the root type's text, then sections of a line of 80 ``=``, ``MSG: name``
    (``pkg/Type`` or ``pkg/msg/Type``) and the text of that type. A section with another
    header (an ``IDL:`` part) or a type defined twice with different texts raises
    :class:`BagError`.
    """
    root, *parts = text.split(_SECTION)
    sections = {_key(type_name): root}
    for part in parts:
        header, _, body = part.partition('\n')
        if not header.startswith(_MSG_PREFIX):
            raise BagError(f'schema {type_name}: section {header!r} is not a MSG: section')
        key = _key(header[len(_MSG_PREFIX):].strip())
        if sections.setdefault(key, body) != body:
            raise BagError(f'schema {type_name}: {"/".join(key)} is defined twice, '
                           f'differently')
    return sections


def upgraded_definition(type_name: str, text: str) -> str:
    """
    ``text`` (a ``ros2msg`` schema of ``type_name``) recomposed as rosbag2 writes it.

    Raises
    ------
    BagError
        If the schema lacks the definition of a type its fields use.

    """
    sections = definition_sections(type_name, text)

    def msg_text(name: str) -> str:
        found = sections.get(_key(name))
        if found is None:
            raise BagError(f'schema {type_name}: no definition of {name}, which a field uses')
        return found

    return compose_definition(type_name, msg_text)


@dataclass
class UpgradeReport:
    """
    What :func:`upgrade` did.

    ``upgraded`` holds the (file, backup) pairs rewritten, ``types`` the types whose schema
    text changed, ``message_count`` the messages of the bag (copied unchanged).
    """

    path: Path
    upgraded: list[tuple[Path, Path]] = field(default_factory=list)
    types: list[str] = field(default_factory=list)
    message_count: int = 0

    def lines(self) -> list[str]:
        """Say what was done, in one line."""
        if not self.upgraded:
            return [f'{self.path}: schemas already as rosbag2 writes them, nothing to '
                    f'upgrade ({self.message_count} messages)']
        backups = ', '.join(b.name for _, b in self.upgraded)
        return [f'upgraded {self.path}: rewrote the schemas of {", ".join(self.types)}; '
                f'{self.message_count} messages copied unchanged; original kept as '
                f'{backups}']


def upgrade(path: str | os.PathLike) -> UpgradeReport:
    """
    Rewrite the schemas of the bag directory ``path`` in place as rosbag2 writes them.

    A file whose schemas are right already is left alone (no backup): upgrading twice
    changes nothing the second time.

    Raises
    ------
    BagError
        If ``path`` is not a bag directory, a file is truncated (repair it first) or not a
        rosbag2 MCAP file, a schema cannot be recomposed, or a backup exists already.

    """
    directory, files, _ = files_to_rewrite(path, UPGRADE_BACKUP_SUFFIX, 'upgrade')
    report = UpgradeReport(directory)
    plans = []
    # Everything is checked before anything is written: a refused bag is left as it was.
    for mcap_path in files:
        opened = McapFile(mcap_path)       # refuses a file that is not rosbag2 MCAP
        scan = opened.scan or scan_file(mcap_path)
        if not scan.complete:
            raise BagError(f'{mcap_path}: {scan.damage}: run suspension bag repair '
                           f'{directory} first')
        if any(m.sequence for m in scan.messages):
            # The writer sets no sequence numbers: copying would lose them.
            raise BagError(f'{mcap_path}: messages carry sequence numbers; not a bag this '
                           f'project wrote, left alone')
        texts = {}
        for schema_id, schema in scan.schemas.items():
            old = schema.data.decode('utf-8')
            texts[schema_id] = (upgraded_definition(schema.name, old)
                                if schema.encoding == SCHEMA_ENCODING else old)
            if texts[schema_id] != old and schema.name not in report.types:
                report.types.append(schema.name)
        report.message_count += len(scan.messages)
        if any(texts[i] != s.data.decode('utf-8') for i, s in scan.schemas.items()):
            plans.append((scan, texts))
    for scan, texts in plans:
        report.upgraded.append(_rewrite(directory, scan, texts))
    return report


def _identity(scan) -> list[tuple]:
    """Every message of a scanned file as (topic, data, log time, publish time), in order."""
    topic = {cid: channel.topic for cid, channel in scan.channels.items()}
    return [(topic[m.channel_id], m.data, m.log_time, m.publish_time) for m in scan.messages]


def _rewrite(directory: Path, scan, texts: dict[int, str]) -> tuple[Path, Path]:
    """Write the file again with the new schema texts, check it, swap it in."""
    original = scan.path
    backup = original.with_name(original.name + UPGRADE_BACKUP_SUFFIX)
    temporary = original.with_name(original.name + '.upgrading')
    temporary.unlink(missing_ok=True)
    writer = BagWriter._into_file(directory, temporary)
    try:
        for found in file_attachments(original):     # the run's configuration, kept
            writer.add_attachment(found.name, found.data, found.media_type, found.log_time)
        for cid in sorted(scan.channels):
            channel = scan.channels[cid]
            schema = scan.schemas[channel.schema_id]
            writer.add_topic(channel.topic, schema.name,
                             channel.metadata.get('offered_qos_profiles', ''),
                             type_description_hash=channel.metadata.get('topic_type_hash', ''),
                             definition=texts[channel.schema_id])
        for m in scan.messages:
            writer.write(scan.channels[m.channel_id].topic, m.data, m.log_time,
                         m.publish_time)
        summary = writer._file_summary()
        summary.relative_path = original.name
        writer._finish_file(bag_metadata([summary]))
        if _identity(scan_file(temporary)) != _identity(scan):
            raise BagError(f'{original}: the rewritten file does not hold the same messages; '
                           f'original left in place')
    except BaseException:
        if not writer.closed:
            writer._file.close()
        temporary.unlink(missing_ok=True)
        raise
    os.replace(original, backup)
    os.replace(temporary, original)
    return original, backup
