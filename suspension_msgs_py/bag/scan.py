"""
Reading an MCAP file record by record, up to its footer or its first damage.

What a file cut short by a killed recorder still holds: every message of its completed
chunks. :class:`~suspension_msgs_py.bag.reader.BagReader` reads such a file through this
scan, and :func:`~suspension_msgs_py.bag.repair.repair` rewrites it from the scan.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import io
from pathlib import Path
import struct

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Message, Schema
from mcap.stream_reader import breakup_chunk
from suspension_msgs_py.bag.layout import BagError, MAGIC

_RECORD_HEAD = struct.Struct('<BQ')


@dataclass
class Scan:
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
        """Return the one line saying what the cut file holds and what to do."""
        return (f'{self.path}: {self.damage}: truncated after {len(self.messages)} '
                f'messages; run suspension bag repair {directory}')


def scan_file(path: Path) -> Scan:
    """
    Read ``path`` record by record; stop at the footer or at the first damage.

    Messages count only once their record (a chunk, for chunked files) is complete and
    decodes: a chunk cut by a kill is dropped whole.
    """
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BagError(f'{path}: cannot read ({exc.strerror})') from None
    scan = Scan(path, len(data))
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


def _take_record(scan: Scan, opcode: int, length: int,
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


def _keep(scan: Scan, record) -> None:
    if isinstance(record, Schema):
        scan.schemas[record.id] = record
    elif isinstance(record, Channel):
        scan.channels[record.id] = record
    elif isinstance(record, Message):
        scan.messages.append(record)
