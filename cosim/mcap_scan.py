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
OUTSIDE_CHUNKS = ("the data section fails its CRC (every chunk is sound: the damage is outside the chunks, in "
                  "metadata, attachments, the header or indexes)")
#: What a damaged record raises while it is parsed.
_PARSE_ERRORS = (McapError, struct.error, ValueError, UnicodeDecodeError, EOFError, OverflowError, MemoryError)


@dataclass(frozen=True)
class Damage:
    start: int           #: first byte affected (offset in the file)
    end: int             #: one past the last byte skipped
    what: str
    first_ns: int | None = None    #: for a skipped chunk: the log times of its messages (from its index or header)
    last_ns: int | None = None

    def __str__(self) -> str:
        return f"bytes {self.start}-{self.end} ({self.end - self.start} bytes): {self.what}"


@dataclass
class _Summary:
    """The records of a summary section that the scan uses."""

    schemas: list[Schema] = field(default_factory=list)
    channels: list[Channel] = field(default_factory=list)
    chunks: list[ChunkIndex] = field(default_factory=list)
    metadata: list[MetadataIndex] = field(default_factory=list)
    attachments: list[AttachmentIndex] = field(default_factory=list)
    message_counts: dict[int, int] | None = None      #: channel id -> messages written (Statistics)
    start: int = 0                                    #: its offset in the file

    def add(self, record: McapRecord | None) -> None:
        lists = {Schema: self.schemas, Channel: self.channels, ChunkIndex: self.chunks,
                 MetadataIndex: self.metadata, AttachmentIndex: self.attachments}
        if type(record) in lists:
            lists[type(record)].append(record)
        elif isinstance(record, Statistics):
            self.message_counts = dict(record.channel_message_counts)



def _span(times: tuple[int, int], source: str) -> str:
    """'messages of t = a-b s <source>': a skipped chunk's time span, for its damage entry."""
    return f"messages of t = {times[0] / 1e9:.6g}-{times[1] / 1e9:.6g} s {source}"


def _summary_crc_matches(view: mmap.mmap, start: int, footer_at: int, stored: int) -> bool:
    """Whether the summary (from `start`) and the footer up to its CRC field match the CRC it stores."""
    with memoryview(view) as whole:
        return zlib.crc32(whole[start:footer_at + _FOOTER_BYTES - 4]) == stored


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
    #: False: no pass over the whole file first (data-section CRC, summary): for reading the first records only
    verify: bool = True
    damage: list[Damage] = field(default_factory=list)
    complete: bool = False       #: footer, matching summary CRC and closing magic all found
    cut_off_at: int | None = None  #: where a file that ends early (its writer died) stops being readable
    message_counts: dict[int, int] | None = None  #: channel id -> messages written, from a sound summary
    _outside_sound: bool | None = field(default=None, init=False, repr=False)
    _data_end_at: int | None = field(default=None, init=False, repr=False)   #: where the framed DataEnd ends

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
        if view[:len(MAGIC)] != MAGIC:
            raise LogError(f"{self.path}: not an MCAP file (no MCAP magic at its start)")
        self._outside_sound = self._data_section_sound(view) if self.verify else None
        summary = self._sound_summary(view) if self.verify else None
        if summary is not None:
            self.message_counts = summary.message_counts
        if summary is not None and summary.chunks:
            yield from self._by_index(view, summary)
        else:
            yield from self._by_framing(view)

    def _by_framing(self, view: mmap.mmap) -> Iterator[McapRecord]:
        """Record after record from the start: for a file without a sound summary (cut off, or damaged there)."""
        size = len(view)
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
                    self.damage.append(Damage(0, position, OUTSIDE_CHUNKS))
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

    # ------------------------------------------------------------------ by the summary's indexes

    def _sound_summary(self, view: mmap.mmap) -> _Summary | None:
        """The summary section, if the file ends in a footer and closing magic and the summary matches the CRC
        the footer holds (a summary without a CRC is not trusted); else None."""
        footer_at = len(view) - len(MAGIC) - _FOOTER_BYTES
        if footer_at < len(MAGIC) or view[len(view) - len(MAGIC):] != MAGIC or \
                _HEAD.unpack_from(view, footer_at) != (Opcode.FOOTER, _FOOTER_BYTES - _HEAD.size):
            return None
        footer = Footer.read(ReadDataStream(BytesIO(view[footer_at + _HEAD.size:footer_at + _FOOTER_BYTES])))
        start = footer.summary_start
        if not footer.summary_crc or not len(MAGIC) <= start <= footer_at:
            return None
        if not _summary_crc_matches(view, start, footer_at, footer.summary_crc):
            return None
        summary, position = _Summary(start=start), start
        try:
            while position < footer_at:
                opcode, length = _HEAD.unpack_from(view, position)
                record = _parse(opcode, view[position + _HEAD.size:position + _HEAD.size + length])
                summary.add(record)
                position += _HEAD.size + length
        except _PARSE_ERRORS:
            return None
        return summary if position == footer_at else None

    def _by_index(self, view: mmap.mmap, summary: _Summary) -> Iterator[McapRecord]:
        """Every record the summary indexes, each read at its own offset: a damaged record costs only itself, and
        the chunks' time spans come from the CRC-checked index, not from the damaged bytes."""
        yield from summary.schemas
        yield from summary.channels
        for opcode, indexes in ((Opcode.METADATA, summary.metadata), (Opcode.ATTACHMENT, summary.attachments)):
            for index in indexes:
                record = self._indexed(view, index.offset, index.length, opcode)
                if record is not None:
                    yield record
        for index in sorted(summary.chunks, key=lambda c: c.chunk_start_offset):
            start, end = index.chunk_start_offset, index.chunk_start_offset + index.chunk_length
            times = (index.message_start_time, index.message_end_time)
            record = self._indexed(view, start, index.chunk_length, Opcode.CHUNK, times)
            if isinstance(record, Chunk):
                yield from self._chunk_records(record, start, end, times, "as the index says")
        if self._data_end_at != summary.start:       # the summary starts where the data section ends
            self.damage.append(Damage(len(MAGIC), summary.start, "the records up to the summary do not frame to "
                                                                 "its start (a record's length is damaged)"))
        elif self._outside_sound is False and not self.damage:
            self.damage.append(Damage(0, len(view), OUTSIDE_CHUNKS))
        self.complete = True

    def _indexed(self, view: mmap.mmap, offset: int, length: int, opcode: int,
                 times: tuple[int, int] | None = None) -> McapRecord | None:
        """The record of type `opcode` an index points at, parsed from the index's length (not the record's own
        header, which only the data section's CRC covers); None (and a damage entry) if it does not parse."""
        end = offset + length
        what = Opcode(opcode).name.lower()
        if offset < len(MAGIC) or end > len(view) or length < _HEAD.size:
            self.damage.append(Damage(offset, min(end, len(view)), f"the index of a {what} points outside the file; "
                                                                   "skipped", *(times or (None, None))))
            return None
        try:
            return _parse(opcode, view[offset + _HEAD.size:end])
        except _PARSE_ERRORS as error:
            span = f" ({_span(times, 'as the index says')})" if times else ""
            self.damage.append(Damage(offset, end, f"an indexed {what} does not parse ({error}); skipped{span}",
                                      *(times or (None, None))))
            return None

    # ------------------------------------------------------------------ chunks

    def _chunk_records(self, chunk: Chunk, start: int, end: int, times: tuple[int, int] | None = None,
                       source: str = "as its header says") -> Iterator[McapRecord]:
        times = times or (chunk.message_start_time, chunk.message_end_time)
        span = _span(times, source)
        if chunk.uncompressed_size > MAX_CHUNK_UNCOMPRESSED_BYTES:
            self.damage.append(Damage(start, end, f"a chunk claims {chunk.uncompressed_size} bytes unpacked (more "
                                                  f"than {MAX_CHUNK_UNCOMPRESSED_BYTES}); skipped ({span})", *times))
            return
        try:
            stream, length = get_chunk_data_stream(chunk, validate_crc=True)
        except Exception as error:  # noqa: BLE001 - lz4 and zstd raise their own types for damaged input
            what = "fails its CRC" if "crc" in str(error).lower() else f"does not decompress ({error})"
            self.damage.append(Damage(start, end, f"a chunk {what}; skipped ({span})", *times))
            return
        while stream.count < length:
            try:
                opcode, record_length = stream.read1(), stream.read8()
                record = _parse(opcode, stream.read(record_length)) if record_length else None
            except _PARSE_ERRORS as error:
                self.damage.append(Damage(start, end, f"a chunk's records do not parse ({error}); the rest of the "
                                                      f"chunk is skipped ({span})", *times))
                return
            if isinstance(record, (Schema, Channel, Message)):
                yield record

    # ------------------------------------------------------------------ the end

    def _data_section_sound(self, view: mmap.mmap) -> bool | None:
        """Whether the data section matches the CRC in its DataEnd record; None if the writer stored none,
        False also when the records cannot be framed up to a DataEnd (a cut-off or damaged file)."""
        position = len(MAGIC)
        while position + _HEAD.size <= len(view):
            opcode, length = _HEAD.unpack_from(view, position)
            end = position + _HEAD.size + length
            if not _defined(opcode) or end > len(view):
                return False
            if opcode == Opcode.DATA_END:
                self._data_end_at = end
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
        if footer.summary_crc and not _summary_crc_matches(view, summary_start, position, footer.summary_crc):
            self.damage.append(Damage(summary_start, position + _FOOTER_BYTES - 4, "the summary section fails its CRC"))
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
