"""
MCAP attachments of a bag: files carried beside the messages (the run's configuration).

The writer puts an attachment into the data section at once (outside any chunk), so it is
on disk before the first message and survives a kill or a full disk. It is read back from
the summary's attachment index when the file has one, else by walking the file's records
from the start (only their headers: the bodies of other records are skipped, not read),
so a file cut short still gives its attachments. Nothing here decompresses a chunk.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
import struct
from typing import Iterator, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Attachment
from suspension_msgs_py.bag.layout import MAGIC

_RECORD_HEAD = struct.Struct('<BQ')
#: The attachment that holds a run's configuration (scenario, plant, sensors, gains), YAML.
RUN_CONFIG = 'suspension/run_config.yaml'
YAML_MEDIA_TYPE = 'application/yaml'


class BagAttachment(NamedTuple):
    """One attachment: its name, media type, times (ns) and bytes."""

    name: str
    media_type: str
    log_time: int
    create_time: int
    data: bytes


def file_attachments(path: str | os.PathLike) -> Iterator[BagAttachment]:
    """
    Yield the attachments of one MCAP file, in file order, up to its footer or first damage.

    A file that is not MCAP, or is cut inside a record, just ends the walk there.
    """
    with open(path, 'rb') as stream:
        size = os.fstat(stream.fileno()).st_size
        if stream.read(len(MAGIC)) != MAGIC:
            return
        while True:
            head = stream.read(_RECORD_HEAD.size)
            if len(head) < _RECORD_HEAD.size:
                return
            opcode, length = _RECORD_HEAD.unpack(head)
            if opcode == Opcode.FOOTER:
                return
            # A damaged length can point past the file, or past what seek takes at all.
            if length > size - stream.tell():
                return
            if opcode != Opcode.ATTACHMENT:
                stream.seek(length, io.SEEK_CUR)
                continue
            body = stream.read(length)
            if len(body) < length:
                return
            try:
                record = Attachment.read(ReadDataStream(io.BytesIO(body)))
            except Exception:   # noqa: BLE001 - a damaged record ends the walk
                return
            yield BagAttachment(record.name, record.media_type, record.log_time,
                                record.create_time, bytes(record.data))


def attachment(files: list[Path], name: str) -> BagAttachment | None:
    """Return the first attachment called ``name`` among ``files`` (MCAP files), or None."""
    for path in files:
        for found in file_attachments(path):
            if found.name == name:
                return found
    return None


__all__ = ['BagAttachment', 'RUN_CONFIG', 'YAML_MEDIA_TYPE', 'attachment', 'file_attachments']
