"""Read an MCAP file record by record, check every CRC it carries, and carry on past damage.

mcap's own readers stop at the first bad record, and check no CRC unless asked (then the first
mismatch ends the read). This scanner frames the records itself, over a memory map:

- a chunk whose records fail their CRC, or that does not decompress, is skipped and reported with
  its byte range and the time span its header claims;
- a record that runs past the end of the file, or has an opcode MCAP does not define, ends the
  framing there: the scan looks for the next chunk whose CRC matches (a false start is a 1 in 4e9
  event) and goes on from it;
- the data section's CRC (in DataEnd) and the summary's (in the Footer) are checked when the writer
  stored them (0 means it did not);
- the file is complete only with a Footer whose summary CRC matches, followed by the closing magic.

Records are yielded as mcap's record classes, the records of a chunk in place of the chunk;
the summary section (repeated schemas and channels, indexes) is checked, not yielded.
"""

from __future__ import annotations

import mmap
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import get_chunk_data_stream

from components.errors import LogError

MAGIC = b"\x89MCAP0\r\n"
_HEAD = struct.Struct("<BQ")           # opcode, record length
_FOOTER_BYTES = _HEAD.size + 8 + 8 + 4
#: A chunk claiming to unpack to more than this is refused unread (a decompression bomb or damage).
MAX_CHUNK_UNCOMPRESSED_BYTES = 512 * 2**20
_READERS = {Opcode.ATTACHMENT: Attachment.read, Opcode.ATTACHMENT_INDEX: AttachmentIndex.read,
            Opcode.CHANNEL: Channel.read, Opcode.CHUNK: Chunk.read, Opcode.CHUNK_INDEX: ChunkIndex.read,
            Opcode.DATA_END: DataEnd.read, Opcode.FOOTER: Footer.read, Opcode.HEADER: Header.read,
            Opcode.MESSAGE_INDEX: MessageIndex.read, Opcode.METADATA: Metadata.read,
            Opcode.METADATA_INDEX: MetadataIndex.read, Opcode.SCHEMA: Schema.read,
            Opcode.STATISTICS: Statistics.read, Opcode.SUMMARY_OFFSET: SummaryOffset.read}
#: What a damaged record raises while it is parsed.
_PARSE_ERRORS = (McapError, struct.error, ValueError, UnicodeDecodeError, EOFError, OverflowError, MemoryError)


@dataclass(frozen=True)
class Damage:
    start: int           #: first byte affected (offset in the file)
    end: int             #: one past the last byte skipped
    what: str

    def __str__(self) -> str:
        return f"bytes {self.start}-{self.end} ({self.end - self.start} bytes): {self.what}"


def _defined(opcode: int) -> bool:
    """An opcode of the specification, or one of the private range (0x80-0xFF) a reader must skip."""
    return opcode in Opcode._value2member_map_ or opcode >= 0x80


def _parse(opcode: int, body: bytes) -> McapRecord | None:
    """One record from its body; None for an opcode we do not read (skipped, as the spec says)."""
    if opcode == Opcode.MESSAGE:
        return Message.read(ReadDataStream(BytesIO(body)), len(body))
    reader = _READERS.get(opcode)
    if reader is None:
        return None
    stream = ReadDataStream(BytesIO(body))
    record = reader(stream)
    if stream.count > len(body):
        raise ValueError("record longer than its length")
    return record


def _chunk_is_consistent(body: bytes) -> bool:
    """Whether a record body is laid out as a chunk: a known compression and a data length that fills it."""
    if len(body) < 40:
        return False
    compression_length = struct.unpack_from("<I", body, 28)[0]
    if compression_length > 4 or len(body) < 40 + compression_length:
        return False
    compression = body[32:32 + compression_length]
    data_length = struct.unpack_from("<Q", body, 32 + compression_length)[0]
    return compression in (b"", b"lz4", b"zstd") and data_length == len(body) - 40 - compression_length


@dataclass
class McapScan:
    """Scan `path`; iterate `records()` once, then read `damage` and `complete`."""

    path: Path
    damage: list[Damage] = field(default_factory=list)
    complete: bool = False       #: footer, matching summary CRC and closing magic all found
    cut_off_at: int | None = None  #: where a file that ends early (its writer died) stops being readable
    _outside_sound: bool | None = field(default=None, init=False, repr=False)

    def records(self) -> Iterator[McapRecord]:
        try:
            with self.path.open("rb") as file:
                if self.path.stat().st_size == 0:
                    raise LogError(f"{self.path}: an empty file, not an MCAP log")
                with mmap.mmap(file.fileno(), 0, access=mmap.ACCESS_READ) as view:
                    yield from self._scan(view)
        except OSError as error:
            raise LogError(f"{self.path}: cannot read ({error.strerror or error})") from None

    # ------------------------------------------------------------------ framing

    def _scan(self, view: mmap.mmap) -> Iterator[McapRecord]:
        size = len(view)
        if view[:len(MAGIC)] != MAGIC:
            raise LogError(f"{self.path}: not an MCAP file (no MCAP magic at its start)")
        self._outside_sound = self._data_section_sound(view)
        position, in_summary, data_end_seen = len(MAGIC), False, False
        while True:
            if position + _HEAD.size > size:
                self.cut_off_at = position
                return
            opcode, length = _HEAD.unpack_from(view, position)
            end = position + _HEAD.size + length
            if not _defined(opcode) or end > size:
                what = (f"opcode 0x{opcode:02x} is not an MCAP record" if not _defined(opcode)
                        else f"a record of {length} bytes runs past the end of the file")
                resumed = self._resume(view, position + 1)
                if resumed is None:
                    self._check_footer_at_end(view, position, what)
                    return
                self.damage.append(Damage(position, resumed, f"{what}; the records up to the next sound chunk "
                                                             "are skipped"))
                position, in_summary = resumed, False
                continue
            body = view[position + _HEAD.size:end]
            if opcode == Opcode.FOOTER:
                if not data_end_seen:
                    self.damage.append(Damage(len(MAGIC), position, "no DataEnd record before the footer"))
                self._check_footer(view, position, body)
                return
            if opcode == Opcode.DATA_END:
                data_end_seen = in_summary = True
                if self._outside_sound is False and not self.damage:
                    self.damage.append(Damage(0, position, "the data section fails its CRC (every chunk is sound: "
                                                           "the damage is outside the chunks, in metadata, "
                                                           "attachments or indexes)"))
            elif not in_summary:
                yield from self._records_of(opcode, body, position, end)
            position = end

    def _records_of(self, opcode: int, body: bytes, start: int, end: int) -> Iterator[McapRecord]:
        try:
            record = _parse(opcode, body)
        except _PARSE_ERRORS as error:
            self.damage.append(Damage(start, end, f"a record (opcode 0x{opcode:02x}) does not parse ({error}); "
                                                  "skipped"))
            return
        if isinstance(record, Chunk):
            yield from self._chunk_records(record, start, end)
        elif isinstance(record, (Schema, Channel, Message)) and self._outside_sound is False:
            # outside a chunk only its CRC (the data section's) vouches for a record, and it does not match:
            # a damaged byte may have made this one (our writers put these records inside chunks)
            self.damage.append(Damage(start, end, f"a {type(record).__name__} record outside the chunks, in a "
                                                  "data section that fails its CRC; skipped"))
        elif record is not None:
            yield record

    def _resume(self, view: mmap.mmap, after: int) -> int | None:
        """Offset of the next chunk at or after `after` that is laid out as one and whose CRC matches."""
        size = len(view)
        candidate = view.find(bytes([Opcode.CHUNK]), after)
        while candidate != -1 and candidate + _HEAD.size <= size:
            length = _HEAD.unpack_from(view, candidate)[1]
            end = candidate + _HEAD.size + length
            if end <= size:
                body = view[candidate + _HEAD.size:end]
                if _chunk_is_consistent(body) and self._chunk_crc_matches(body):
                    return candidate
            candidate = view.find(bytes([Opcode.CHUNK]), candidate + 1)
        return None

    @staticmethod
    def _chunk_crc_matches(body: bytes) -> bool:
        try:
            chunk = Chunk.read(ReadDataStream(BytesIO(body)))
            if chunk.uncompressed_crc == 0 or chunk.uncompressed_size > MAX_CHUNK_UNCOMPRESSED_BYTES:
                return False
            get_chunk_data_stream(chunk, validate_crc=True)
        except Exception:  # noqa: BLE001 - any failure to decompress a candidate just means "not a chunk here"
            return False
        return True

    # ------------------------------------------------------------------ chunks

    def _chunk_records(self, chunk: Chunk, start: int, end: int) -> Iterator[McapRecord]:
        span = (f"messages of t = {chunk.message_start_time / 1e9:.6g}-{chunk.message_end_time / 1e9:.6g} s "
                "as its header says")
        if chunk.uncompressed_size > MAX_CHUNK_UNCOMPRESSED_BYTES:
            self.damage.append(Damage(start, end, f"a chunk claims {chunk.uncompressed_size} bytes unpacked (more "
                                                  f"than {MAX_CHUNK_UNCOMPRESSED_BYTES}); skipped ({span})"))
            return
        try:
            stream, length = get_chunk_data_stream(chunk, validate_crc=True)
        except Exception as error:  # noqa: BLE001 - lz4 and zstd raise their own types for damaged input
            what = "fails its CRC" if "crc" in str(error).lower() else f"does not decompress ({error})"
            self.damage.append(Damage(start, end, f"a chunk {what}; skipped ({span})"))
            return
        while stream.count < length:
            try:
                opcode, record_length = stream.read1(), stream.read8()
                record = _parse(opcode, stream.read(record_length)) if record_length else None
            except _PARSE_ERRORS as error:
                self.damage.append(Damage(start, end, f"a chunk's records do not parse ({error}); the rest of the "
                                                      f"chunk is skipped ({span})"))
                return
            if isinstance(record, (Schema, Channel, Message)):
                yield record

    # ------------------------------------------------------------------ the end

    @staticmethod
    def _data_section_sound(view: mmap.mmap) -> bool | None:
        """Whether the data section matches the CRC in its DataEnd record; None if the writer stored none,
        False also when the records cannot be framed up to a DataEnd (a cut-off or damaged file)."""
        position = len(MAGIC)
        while position + _HEAD.size <= len(view):
            opcode, length = _HEAD.unpack_from(view, position)
            end = position + _HEAD.size + length
            if not _defined(opcode) or end > len(view):
                return False
            if opcode == Opcode.DATA_END:
                if length < 4:
                    return False
                stored = struct.unpack_from("<I", view, position + _HEAD.size)[0]
                if stored == 0:
                    return None
                with memoryview(view) as whole:
                    return zlib.crc32(whole[:position]) == stored
            position = end
        return False

    def _check_footer(self, view: mmap.mmap, position: int, body: bytes) -> None:
        try:
            footer = Footer.read(ReadDataStream(BytesIO(body)))
        except _PARSE_ERRORS:
            self.damage.append(Damage(position, len(view), "the footer does not parse"))
            return
        summary_start = footer.summary_start or position
        if summary_start > position:
            self.damage.append(Damage(position, len(view), "the footer points past itself"))
            return
        crc_end = position + _FOOTER_BYTES - 4
        if footer.summary_crc and zlib.crc32(view[summary_start:crc_end]) != footer.summary_crc:
            self.damage.append(Damage(summary_start, crc_end, "the summary section fails its CRC"))
            return
        tail = position + _HEAD.size + len(body)
        if view[tail:] != MAGIC:
            self.damage.append(Damage(tail, len(view), "the file does not end with the MCAP magic after its footer"))
            return
        self.complete = True

    def _check_footer_at_end(self, view: mmap.mmap, position: int, what: str) -> None:
        """After framing is lost for good: with a footer where a complete file has it, the bytes between are
        damage; without one, the file was cut off there (a writer that died, or damage we cannot tell from it)."""
        footer_at = len(view) - len(MAGIC) - _FOOTER_BYTES
        if footer_at < position or _HEAD.unpack_from(view, footer_at) != (Opcode.FOOTER, _FOOTER_BYTES - _HEAD.size):
            self.cut_off_at = position
            return
        self.damage.append(Damage(position, footer_at, f"{what}; nothing after it up to the footer could be read"))
        self._check_footer(view, footer_at, view[footer_at + _HEAD.size:footer_at + _FOOTER_BYTES])
