"""
The integrity checks MCAP provides, and what a damaged part of a file is called.

MCAP protects a file three ways (https://mcap.dev/spec): each chunk carries the CRC-32 of
its uncompressed records, the Data End record the CRC-32 of the whole data section (0: not
computed), and the footer the CRC-32 of the summary section. Every chunk read here is
checked against its CRC, its size and, when the summary indexes it, against its index
entry; a chunk that fails is *damaged*, named by its number, byte offset and log-time range
(:class:`Damage`), and either refused in one line (:class:`BagDamaged`) or, when salvaging,
skipped. No exception of the MCAP, zstd or lz4 libraries leaves this module: what does not
decode is damage.
"""

from __future__ import annotations

from dataclasses import dataclass
import io
from pathlib import Path
import struct
import zlib

import lz4.frame
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, Message, Schema
from suspension_msgs_py.bag.layout import BagError
from suspension_msgs_py.timebase import NS_PER_S
import zstandard

_RECORD_HEAD = struct.Struct('<BQ')
#: Chunk record fields before the compression name: start, end time, size, CRC, name length.
_CHUNK_FIELDS = struct.Struct('<QQQII')
_COMPRESSIONS = ('', 'zstd', 'lz4')
#: No chunk of a sane writer expands further (zstd's own limit is about 32000:1 for
#: zeros; the writers here write 256 KiB chunks); a larger claim is a damaged size field.
_MAX_UNCOMPRESSED = 1 << 30
_DATA_END_SIZE = _RECORD_HEAD.size + 4
_FOOTER_SIZE = _RECORD_HEAD.size + 20
_MAGIC_SIZE = 8


class BagDamaged(BagError):
    """A bag file is damaged: one line naming the file, where, and what to do."""


@dataclass(frozen=True)
class Damage:
    """
    One damaged part of an MCAP file.

    Attributes
    ----------
    path : Path
        The file.
    offset : int
        Byte offset of the damaged record (a chunk's start; 0 for the data section).
    what : str
        What is damaged and how (``'chunk 7 (log time 1.204..1.471 s): CRC mismatch'``).
    start_ns, end_ns : int or None
        Log-time range (ns) of the messages lost with it, when the file's index says so.
    lost_bytes : int
        Bytes of the file that no message is read from because of it.

    """

    path: Path
    offset: int
    what: str
    start_ns: int | None = None
    end_ns: int | None = None
    lost_bytes: int = 0

    def describe(self) -> str:
        """Return ``'<file>: byte <offset>: <what>'``."""
        return f'{self.path}: byte {self.offset}: {self.what}'


def advice(directory: Path) -> str:
    """Return what to do about a damaged bag, as the end of a one-line error."""
    return (f'run suspension bag repair {directory} to keep every intact chunk, or score '
            f'the intact part with suspension score --salvage')


def damaged(damage: Damage, directory: Path) -> BagDamaged:
    """Return the one-line error of ``damage`` in the bag ``directory``."""
    return BagDamaged(f'{damage.describe()}; {advice(directory)}')


class ChunkError(Exception):
    """A chunk that fails a check; the message says which check, in plain words."""


def chunk_label(number: int, chunk_index: ChunkIndex | None) -> str:
    """Return ``'chunk N (log time a..b s)'``, times when the index gives them."""
    if chunk_index is None:
        return f'chunk {number}'
    return (f'chunk {number} (log time {chunk_index.message_start_time / NS_PER_S:.3f}..'
            f'{chunk_index.message_end_time / NS_PER_S:.3f} s)')


def parse_chunk(raw: bytes | memoryview, chunk_index: ChunkIndex | None = None) -> Chunk:
    """
    Return the Chunk record ``raw`` (opcode and length included), its fields checked.

    Against ``chunk_index`` (the summary's entry for it) when given. ChunkError if a field
    is impossible or disagrees with the index.
    """
    if len(raw) < _RECORD_HEAD.size + _CHUNK_FIELDS.size:
        raise ChunkError('shorter than a chunk record')
    opcode, length = _RECORD_HEAD.unpack_from(raw, 0)
    if opcode != Opcode.CHUNK:
        raise ChunkError(f'opcode 0x{opcode:02x} where a chunk should start')
    if length != len(raw) - _RECORD_HEAD.size:
        raise ChunkError(f'record length {length} does not match the {len(raw)} bytes of '
                         f'the chunk')
    start, end, size, crc, name_length = _CHUNK_FIELDS.unpack_from(raw, _RECORD_HEAD.size)
    position = _RECORD_HEAD.size + _CHUNK_FIELDS.size
    if position + name_length + 8 > len(raw):
        raise ChunkError(f'compression name of {name_length} bytes runs past the record')
    try:
        compression = bytes(raw[position:position + name_length]).decode('utf-8')
    except UnicodeDecodeError:
        raise ChunkError('compression name is not text') from None
    if compression not in _COMPRESSIONS:
        raise ChunkError(f'unknown compression {compression!r}')
    position += name_length
    (compressed,) = struct.unpack_from('<Q', raw, position)
    position += 8
    if position + compressed != len(raw):
        raise ChunkError(f'{compressed} bytes of records do not fill the record')
    if size > _MAX_UNCOMPRESSED or (compression == '' and size != compressed):
        raise ChunkError(f'uncompressed size {size} is not plausible')
    if chunk_index is not None:
        expected = (chunk_index.message_start_time, chunk_index.message_end_time,
                    chunk_index.uncompressed_size, chunk_index.compression,
                    chunk_index.compressed_size)
        if (start, end, size, compression, compressed) != expected:
            raise ChunkError("its fields disagree with the summary's chunk index")
    return Chunk(compression=compression, data=bytes(raw[position:]), message_start_time=start,
                 message_end_time=end, uncompressed_crc=crc, uncompressed_size=size)


def decompress(compression: str, data: bytes, size: int) -> bytes:
    """Return ``size`` bytes of records from a chunk's ``data``; ChunkError if they are not."""
    try:
        if compression == 'zstd':
            records = zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        elif compression == 'lz4':
            records = lz4.frame.decompress(data)
        else:
            records = data
    except Exception as exc:   # noqa: BLE001 - any decompressor failure is damage
        reason = ' '.join(str(exc).split()) or 'failed'
        raise ChunkError(f'{compression} decompression failed ({reason})') from None
    if len(records) != size:
        raise ChunkError(f'decompresses to {len(records)} bytes, not the {size} it declares')
    return records


def check_crc(records: bytes, crc: int) -> None:
    """Raise ChunkError unless ``records`` have the CRC-32 ``crc`` (0: none was written)."""
    if crc != 0:
        actual = zlib.crc32(records)
        if actual != crc:
            raise ChunkError(f'CRC mismatch (records 0x{actual:08x}, chunk says '
                             f'0x{crc:08x})')


def open_chunk(chunk: Chunk) -> bytes:
    """Return a chunk's records, decompressed, size and CRC checked (else ChunkError)."""
    records = decompress(chunk.compression, chunk.data, chunk.uncompressed_size)
    check_crc(records, chunk.uncompressed_crc)
    return records


def chunk_records(records: bytes, channels: dict[int, Channel] | None = None
                  ) -> list[Schema | Channel | Message]:
    """
    Return the Schema, Channel and Message records of a chunk's decompressed ``records``.

    ``channels`` (id -> Channel) are those known before the chunk; a message of a channel
    neither known nor defined earlier in the chunk is damage. ChunkError for a record that
    runs past the chunk or does not decode.
    """
    known = set() if channels is None else set(channels)
    found: list[Schema | Channel | Message] = []
    position = 0
    while position < len(records):
        if position + _RECORD_HEAD.size > len(records):
            raise ChunkError(f'a record head at byte {position} of the records runs past '
                             f'their end')
        opcode, length = _RECORD_HEAD.unpack_from(records, position)
        start = position + _RECORD_HEAD.size
        end = start + length
        if end > len(records):
            raise ChunkError(f'a record of {length} bytes at byte {position} of the records '
                             f'runs past their end')
        body = ReadDataStream(io.BytesIO(records[start:end]))
        try:
            if opcode == Opcode.MESSAGE:
                record = Message.read(body, length)
                if record.channel_id not in known:
                    raise ChunkError(f'a message of unknown channel id {record.channel_id}')
                found.append(record)
            elif opcode == Opcode.CHANNEL:
                record = Channel.read(body)
                known.add(record.id)
                found.append(record)
            elif opcode == Opcode.SCHEMA:
                found.append(Schema.read(body))
        except ChunkError:
            raise
        except Exception:   # noqa: BLE001 - a record that does not decode is damage
            raise ChunkError(f'record at byte {position} of the records (opcode '
                             f'0x{opcode:02x}) does not decode') from None
        position = end
    return found


def read_indexed_chunk(stream, number: int, chunk_index: ChunkIndex, size: int,
                       channels: dict[int, Channel]) -> list[Schema | Channel | Message]:
    """
    Return the records of the chunk ``chunk_index`` points to, every check passed.

    ChunkError naming what failed; ``size`` is the file's length.
    """
    start, length = chunk_index.chunk_start_offset, chunk_index.chunk_length
    if start < 0 or length < 0 or start + length > size:
        raise ChunkError(f'its index places it at bytes {start}..{start + length}, beyond '
                         f'the file')
    stream.seek(start)
    chunk = parse_chunk(stream.read(length), chunk_index)
    return chunk_records(open_chunk(chunk), channels)


def summary_crc_ok(tail: bytes, summary: bytes, crc: int) -> bool:
    """
    Return whether the summary section checks against the footer's CRC (0: none written).

    ``summary`` is the section, ``tail`` the footer up to its CRC field (the CRC covers both).
    """
    return crc == 0 or zlib.crc32(tail, zlib.crc32(summary)) == crc


def data_end(stream, size: int, summary_start: int) -> tuple[int, int] | None:
    """
    Return (offset, CRC) of the Data End record, or None where it is not found.

    It ends the data section: just before the summary (``summary_start``), or, without one,
    just before the footer.
    """
    offset = (summary_start if summary_start else size - _MAGIC_SIZE - _FOOTER_SIZE) \
        - _DATA_END_SIZE
    if offset < _MAGIC_SIZE:
        return None
    stream.seek(offset)
    raw = stream.read(_DATA_END_SIZE)
    if len(raw) != _DATA_END_SIZE:
        return None
    opcode, length = _RECORD_HEAD.unpack_from(raw, 0)
    if opcode != Opcode.DATA_END or length != 4:
        return None
    (crc,) = struct.unpack_from('<I', raw, _RECORD_HEAD.size)
    return offset, crc


def data_crc(stream, end: int, block: int = 1 << 22) -> int:
    """Return the CRC-32 of the file's bytes 0..``end`` (the data section)."""
    stream.seek(0)
    crc, left = 0, end
    while left > 0:
        data = stream.read(min(block, left))
        if not data:
            break
        crc = zlib.crc32(data, crc)
        left -= len(data)
    return crc


def find_next_chunk(data: bytes, start: int) -> int | None:
    """
    Return the offset of the first intact chunk at or after ``start``, or None.

    Used to go on past damage in a file read record by record: a candidate must parse as
    a chunk record, decompress to its declared size and match its CRC.
    """
    position = data.find(b'\x06', start)
    while position >= 0:
        if position + _RECORD_HEAD.size <= len(data):
            _, length = _RECORD_HEAD.unpack_from(data, position)
            end = position + _RECORD_HEAD.size + length
            if end <= len(data):
                try:
                    chunk = parse_chunk(memoryview(data)[position:end])
                    if chunk.uncompressed_crc != 0:
                        open_chunk(chunk)
                        return position
                except ChunkError:
                    pass
        position = data.find(b'\x06', position + 1)
    return None
