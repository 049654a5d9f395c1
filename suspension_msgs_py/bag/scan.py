"""
Reading an MCAP file record by record, up to the end of its data section.

What a file cut short by a killed recorder still holds: every message of its completed
chunks. :class:`~suspension_msgs_py.bag.reader.BagReader` reads such a file through this
scan, and :func:`~suspension_msgs_py.bag.repair.repair` rewrites it from the scan. A
damaged record in the middle (a chunk failing its CRC, a length field pointing beyond the
file) is listed in :attr:`Scan.damages` and the scan goes on at the next intact chunk
(:func:`~suspension_msgs_py.bag.integrity.find_next_chunk`); damage with no intact chunk
after it ends the file, as a cut does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import io
from pathlib import Path
import struct

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Footer, Header, Message, Schema
from suspension_msgs_py.bag.integrity import (chunk_records, ChunkError, Damage,
                                              find_next_chunk, open_chunk, parse_chunk)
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
    complete: bool = False          # the data section read to its end
    damage: str | None = None       # what ended the file early (a cut), if anything
    damages: list[Damage] = field(default_factory=list)     # skipped damaged records
    chunks: int = 0                 # chunk records met, intact or not

    def truncation(self, directory: Path) -> str:
        """Return the one line saying what the cut file holds and what to do."""
        return (f'{self.path}: {self.damage}: truncated after {len(self.messages)} '
                f'messages; run suspension bag repair {directory}')


def scan_file(path: Path) -> Scan:
    """
    Read ``path`` record by record; stop at the end of the data section or at a cut.

    Messages count only once their record (a chunk, for chunked files) is complete and
    passes its checks: a chunk cut by a kill is dropped whole. Past a damaged record the
    scan goes on at the next intact chunk, if any.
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
    summary = False                 # past the Data End record: only the footer is read
    while True:
        if position + _RECORD_HEAD.size > len(data):
            scan.damage = ('no footer, the writer did not finish' if position == len(data)
                           else f'cut at byte {len(data)} inside a record')
            return scan
        opcode, length = _RECORD_HEAD.unpack_from(data, position)
        end = position + _RECORD_HEAD.size + length
        if scan.header is None and opcode != Opcode.HEADER:
            raise BagError(f'{path}: byte {position}: the first record is not an MCAP header '
                           f'(not an MCAP file, or its start is damaged)')
        if end > len(data):
            reason = f'a record of {length} bytes runs past the end of the file'
        else:
            try:
                reason = None
                footer = _take_record(scan, opcode, length, data[position:end], summary)
            except ChunkError as exc:
                reason = str(exc)
            except Exception as exc:   # noqa: BLE001 - any failure to decode is damage here
                detail = ' '.join(str(exc).split()) or 'no reason given'
                reason = f'a record (opcode 0x{opcode:02x}) does not decode ({detail})'
        if reason is not None:
            following = None if summary else find_next_chunk(data, position + 1)
            if following is None:
                scan.damage = (f'cut at byte {len(data)} inside a record' if end > len(data)
                               else f'byte {position}: {reason}')
                return scan
            scan.damages.append(Damage(path, position, f'{reason}; bytes {position}..'
                                       f'{following} skipped', lost_bytes=following - position))
            position = following
            continue
        position = scan.good_end = end
        summary = summary or opcode == Opcode.DATA_END
        if footer is not None:
            if data[end:end + len(MAGIC)] != MAGIC:
                scan.damage = 'footer without the closing MCAP magic'
                return scan
            scan.complete = True
            return scan


def _take_record(scan: Scan, opcode: int, length: int, record: bytes,
                 summary: bool) -> Footer | None:
    """Keep what a record holds; the footer is returned. In the summary only the footer."""
    body = ReadDataStream(io.BytesIO(record[_RECORD_HEAD.size:]))
    if summary:
        # The summary repeats what the data section holds; it was not trusted (or is
        # absent) when a file is scanned.
        return Footer.read(body) if opcode == Opcode.FOOTER else None
    if opcode == Opcode.HEADER:
        scan.header = Header.read(body)
    elif opcode == Opcode.CHUNK:
        # All of a chunk's records or none: the chunk is decoded (and its CRC checked)
        # before any of them is kept.
        scan.chunks += 1
        try:
            chunk = parse_chunk(record)
            records = chunk_records(open_chunk(chunk), scan.channels)
        except ChunkError as exc:
            raise ChunkError(f'chunk {scan.chunks - 1}: {exc}') from None
        for record in records:
            _keep(scan, record)
    elif opcode == Opcode.SCHEMA:
        _keep(scan, Schema.read(body))
    elif opcode == Opcode.CHANNEL:
        _keep(scan, Channel.read(body))
    elif opcode == Opcode.MESSAGE:
        message = Message.read(body, length)
        if message.channel_id not in scan.channels:
            raise ChunkError(f'a message of unknown channel id {message.channel_id}')
        _keep(scan, message)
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
