# Copyright 2026 hppf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""MCAP integrity: CRCs written after rosbags closes a file, verified chunk by chunk on read.

rosbags writes every CRC field of an MCAP file as 0 ("not computed"), so a damaged region
in the middle of a bag went unnoticed and its garbage reached the tracker. Two halves:

* ``write_crcs`` patches, in place, the three CRCs the MCAP specification defines: each
  chunk's ``uncompressed_crc`` (CRC-32 of the chunk's uncompressed records), the
  ``DataEnd`` ``data_section_crc`` (CRC-32 of every byte from the leading magic up to the
  ``DataEnd`` record, the patched chunk CRCs included) and the ``Footer`` ``summary_crc``
  (CRC-32 from the summary start through the footer's ``summary_offset_start`` field). The
  layout does not change, so one sequential read plus a few 4-byte writes suffice, where a
  rewrite through the ``mcap`` writer would write the whole file a second time.
* ``McapIndex`` opens one file for reading: it parses the summary (checked against its CRC)
  or, when the summary is damaged, falls back to a linear scan of the data section; and
  ``read_chunk`` returns one chunk's messages after checking its CRC, or raises
  ``DamagedChunkError`` when the chunk does not match its CRC, cannot be decompressed or parsed.
  Each chunk is read exactly once per pass, so verification costs no second read.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import BinaryIO

from mcap.records import Channel, ChunkIndex, Footer, MetadataIndex, Schema, Statistics
from mcap.stream_reader import StreamReader
from rosbags.rosbag2.storage_mcap import decompress

from hppf_ros.data.bag.errors import BagError

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_METADATA = 0x0C
OP_DATA_END = 0x0F

#: opcode (1) + record length (8): what precedes every record body.
RECORD_HEAD = 9
#: Footer record: head + summary_start (8) + summary_offset_start (8) + summary_crc (4).
FOOTER_SIZE = RECORD_HEAD + 20
#: Offset of ``uncompressed_crc`` inside a chunk record body (after 3 uint64 fields).
CHUNK_CRC_AT = 24

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_HEAD = struct.Struct("<BQ")
_CHUNK_FIXED = struct.Struct("<QQQI")
_MESSAGE_FIXED = struct.Struct("<HIQQ")


class DamagedChunkError(Exception):
    """One chunk does not match its CRC, or cannot be decompressed or parsed (``reason``)."""


@dataclass(frozen=True)
class DamagedRegion:
    """A chunk whose messages were skipped: its topics and bag-time range (ns, inclusive)."""

    topics: tuple[str, ...]
    start_ns: int
    end_ns: int
    reason: str = ""


@dataclass
class BagDamage:
    """What a reader found damaged: the skipped chunks and the frame sets they cost."""

    regions: list[DamagedRegion] = field(default_factory=list)
    frame_sets_skipped: int = 0


@dataclass(frozen=True)
class McapChannel:
    """A channel of one MCAP file: its id there, topic and ROS message type."""

    id: int
    topic: str
    msgtype: str


@dataclass(frozen=True)
class McapChunk:
    """Where one chunk lies and what it holds, from the summary or a linear scan."""

    offset: int
    length: int
    start_ns: int
    end_ns: int
    channel_ids: tuple[int, ...]
    #: offsets of the chunk's MessageIndex records by channel id (empty if unknown)
    message_index_offsets: dict[int, int] = field(default_factory=dict)
    message_index_length: int = 0


# ---- writing ---------------------------------------------------------------------------


def _chunk_payload(body: bytes | memoryview) -> tuple[int, int, str, memoryview]:
    """``(uncompressed_size, stored crc, compression, compressed data)`` of a chunk body."""
    view = memoryview(body)
    _start, _end, size, crc = _CHUNK_FIXED.unpack_from(view, 0)
    at = _CHUNK_FIXED.size
    (name_len,) = _U32.unpack_from(view, at)
    compression = bytes(view[at + 4:at + 4 + name_len]).decode()
    at += 4 + name_len
    (data_len,) = _U64.unpack_from(view, at)
    at += 8
    if at + data_len > len(view):
        raise DamagedChunkError(f"chunk data ({data_len} bytes) runs past its record")
    return size, crc, compression, view[at:at + data_len]


def _uncompressed(body: bytes | memoryview) -> tuple[bytes | memoryview, int]:
    """A chunk's uncompressed records and its stored CRC; ``DamagedChunkError`` if unreadable."""
    try:
        size, crc, compression, data = _chunk_payload(body)
        raw = data if compression == "" else decompress(bytes(data), compression, size, 0)
    except DamagedChunkError:
        raise
    except Exception as err:  # noqa: BLE001 - struct, unicode, zstd, lz4 and rosbags errors
        raise DamagedChunkError(f"cannot decompress ({err})") from err
    if len(raw) != size:
        raise DamagedChunkError(f"uncompressed size {len(raw)} differs from the recorded {size}")
    return raw, crc


def _read_head(f: BinaryIO, at: int) -> tuple[int, int]:
    f.seek(at)
    head = f.read(RECORD_HEAD)
    if len(head) != RECORD_HEAD:
        raise BagError(f"{getattr(f, 'name', '?')}: MCAP record at byte {at} is truncated")
    return _HEAD.unpack(head)


def write_crcs(path: str | Path) -> int:
    """Set every chunk CRC, the data-section CRC and the summary CRC of an MCAP file.

    The file is patched in place (same size, same layout) in one sequential pass; returns
    the number of chunks. Raises ``BagError`` if the file is not a complete MCAP file.
    """
    path = Path(path)
    with path.open("r+b") as f:
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{path}: not an MCAP file (bad magic)")
        size = f.seek(0, 2)
        data_crc = zlib.crc32(MAGIC)
        at, chunks = len(MAGIC), 0
        while True:
            op, length = _read_head(f, at)
            if op == OP_DATA_END:
                break
            if op == OP_FOOTER or at + RECORD_HEAD + length > size:
                raise BagError(f"{path}: MCAP data section has no DataEnd record")
            body = bytearray(f.read(length))
            if op == OP_CHUNK:
                try:
                    raw, _ = _uncompressed(body)
                except DamagedChunkError as err:
                    raise BagError(f"{path}: chunk at byte {at}: {err}") from err
                _U32.pack_into(body, CHUNK_CRC_AT, zlib.crc32(raw))
                f.seek(at + RECORD_HEAD + CHUNK_CRC_AT)
                f.write(body[CHUNK_CRC_AT:CHUNK_CRC_AT + 4])
                chunks += 1
            data_crc = zlib.crc32(_HEAD.pack(op, length), data_crc)
            data_crc = zlib.crc32(body, data_crc)
            at += RECORD_HEAD + length
        f.seek(at + RECORD_HEAD)
        f.write(_U32.pack(data_crc))
        footer_at = size - len(MAGIC) - FOOTER_SIZE
        op, _ = _read_head(f, footer_at)
        if op != OP_FOOTER:
            raise BagError(f"{path}: MCAP file has no footer")
        (summary_start,) = _U64.unpack(f.read(8))
        start = summary_start or footer_at
        f.seek(start)
        summary_crc = zlib.crc32(f.read(footer_at + FOOTER_SIZE - 4 - start))
        f.seek(footer_at + FOOTER_SIZE - 4)
        f.write(_U32.pack(summary_crc))
    return chunks


# ---- reading ---------------------------------------------------------------------------


def _records(raw: bytes | memoryview) -> list[tuple[int, memoryview]]:
    """``(opcode, body)`` of every record in a byte run; ``DamagedChunkError`` on overruns."""
    view = memoryview(raw)
    out, at = [], 0
    while at < len(view):
        if at + RECORD_HEAD > len(view):
            raise DamagedChunkError(f"record head at byte {at} truncated")
        op, length = _HEAD.unpack_from(view, at)
        at += RECORD_HEAD
        if at + length > len(view):
            raise DamagedChunkError(f"record of {length} bytes at byte {at} runs past the chunk")
        out.append((op, view[at:at + length]))
        at += length
    return out


def _string(view: memoryview, at: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(view, at)
    if at + 4 + n > len(view):
        raise DamagedChunkError("string runs past its record")
    return bytes(view[at + 4:at + 4 + n]).decode(), at + 4 + n


def _schema_name(body: memoryview) -> tuple[int, str]:
    (sid,) = _U16.unpack_from(body, 0)
    return sid, _string(body, 2)[0]


def _channel(body: memoryview) -> tuple[int, int, str]:
    cid, sid = struct.unpack_from("<HH", body, 0)
    return cid, sid, _string(body, 4)[0]


class McapIndex:
    """The channels and chunks of one MCAP file, and verified reads of single chunks.

    ``has_crcs`` is whether any chunk carries a CRC (files from older versions of this
    package or other tools have none and are read unverified). ``summary_damaged`` holds
    the reason the summary was not used (a linear scan of the data section replaced it).
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.channels: dict[int, McapChannel] = {}
        self.chunks: list[McapChunk] = []
        self.message_counts: dict[int, int] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self.has_crcs = False
        self.summary_damaged = ""
        try:
            self._f: BinaryIO = self.path.open("rb")
        except OSError as err:
            raise BagError(f"{self.path}: cannot open bag: {err}") from err
        try:
            self._open()
        except BaseException:
            self._f.close()
            raise

    def close(self) -> None:
        """Close the file."""
        self._f.close()

    def _open(self) -> None:
        f = self._f
        if f.read(len(MAGIC)) != MAGIC:
            raise BagError(f"{self.path}: cannot open bag: not an MCAP file (bad magic)")
        size = f.seek(0, 2)
        footer_at = size - len(MAGIC) - FOOTER_SIZE
        reason = ""
        footer = None
        if footer_at < len(MAGIC):
            reason = "file too short for a footer"
        else:
            f.seek(footer_at)
            tail = f.read(FOOTER_SIZE + len(MAGIC))
            op, length = _HEAD.unpack_from(tail, 0)
            if op != OP_FOOTER or length != 20 or tail[-len(MAGIC):] != MAGIC:
                reason = "no MCAP footer at the end"
            else:
                footer = Footer(*struct.unpack_from("<QQI", tail, RECORD_HEAD))
        if footer is not None and footer.summary_start:
            reason = self._read_summary(footer, footer_at)
        elif footer is not None:
            reason = "no summary section"
        if reason:
            self.summary_damaged = reason
            self._scan(footer_at if footer is not None else size)

    def _read_summary(self, footer: Footer, footer_at: int) -> str:
        """Parse the summary; the reason it cannot be used, or ``""``."""
        f = self._f
        if not len(MAGIC) <= footer.summary_start <= footer_at:
            return f"summary offset {footer.summary_start} outside the file"
        f.seek(footer.summary_start)
        summary = f.read()  # through the footer and the closing magic, as StreamReader wants
        if footer.summary_crc:
            crc = zlib.crc32(memoryview(summary)[:footer_at + FOOTER_SIZE - 4
                                                 - footer.summary_start])
            if crc != footer.summary_crc:
                return (f"summary CRC {crc:#010x} differs from the footer's "
                        f"{footer.summary_crc:#010x}")
        schemas: dict[int, str] = {}
        channels: list[Channel] = []
        metadata_indexes: list[MetadataIndex] = []
        try:
            for record in StreamReader(BytesIO(summary), skip_magic=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels.append(record)
                elif isinstance(record, ChunkIndex):
                    self.chunks.append(McapChunk(
                        record.chunk_start_offset, record.chunk_length,
                        record.message_start_time, record.message_end_time,
                        tuple(record.message_index_offsets), dict(record.message_index_offsets),
                        record.message_index_length))
                elif isinstance(record, Statistics):
                    self.message_counts = dict(record.channel_message_counts)
                elif isinstance(record, MetadataIndex):
                    metadata_indexes.append(record)
        except Exception as err:  # noqa: BLE001 - the mcap library raises several types
            self.chunks.clear()
            return f"summary cannot be parsed ({err})"
        self.channels = {c.id: McapChannel(c.id, c.topic, schemas.get(c.schema_id, ""))
                         for c in channels}
        try:
            for index in metadata_indexes:
                f.seek(index.offset)
                op, length = _read_head(f, index.offset)
                if op == OP_METADATA:
                    self._add_metadata(memoryview(f.read(length)))
        except (DamagedChunkError, struct.error, UnicodeDecodeError) as err:
            return f"metadata record cannot be parsed ({err})"
        self._check_crcs()
        return ""

    def _add_metadata(self, body: memoryview) -> None:
        name, at = _string(body, 0)
        (n,) = _U32.unpack_from(body, at)
        at, end, values = at + 4, at + 4 + n, {}
        while at < end:
            key, at = _string(body, at)
            values[key], at = _string(body, at)
        self.metadata[name] = values

    def _check_crcs(self) -> None:
        """Whether the chunks carry CRCs: the first chunk's CRC field says for the writer."""
        if self.chunks:
            first = self.chunks[0]
            self._f.seek(first.offset + RECORD_HEAD + CHUNK_CRC_AT)
            self.has_crcs = _U32.unpack(self._f.read(4))[0] != 0

    def _scan(self, data_end: int) -> None:
        """Index the data section record by record (the summary could not be used).

        Chunks are decompressed to find the schemas and channels rosbags writes inside
        them; a chunk that cannot be read is kept (its damage is reported when read). If
        the record structure itself is broken the file is refused.
        """
        f, at = self._f, len(MAGIC)
        schemas: dict[int, str] = {}
        channels: dict[int, tuple[int, str]] = {}
        counts: dict[int, int] = {}
        data_crc = zlib.crc32(MAGIC)
        while True:
            if at + RECORD_HEAD > data_end:
                raise BagError(f"{self.path}: summary damaged ({self.summary_damaged}) and the "
                               f"data section ends without a DataEnd record at byte {at}")
            op, length = _read_head(f, at)
            if op not in (OP_HEADER, OP_SCHEMA, OP_CHANNEL, OP_CHUNK, OP_MESSAGE_INDEX,
                          OP_METADATA, OP_DATA_END, 0x09, 0x0A) or \
                    at + RECORD_HEAD + length > data_end:
                raise BagError(f"{self.path}: summary damaged ({self.summary_damaged}) and the "
                               f"data section is damaged at byte {at}; cannot read the bag")
            body = memoryview(f.read(length))
            if op == OP_DATA_END:
                stored = _U32.unpack_from(body, 0)[0] if length >= 4 else 0
                if stored and stored != data_crc:
                    raise BagError(f"{self.path}: summary damaged ({self.summary_damaged}) "
                                   f"and the data-section CRC does not match; cannot read "
                                   f"the bag")
                break
            data_crc = zlib.crc32(body, zlib.crc32(_HEAD.pack(op, length), data_crc))
            if op == OP_SCHEMA:
                sid, name = _schema_name(body)
                schemas[sid] = name
            elif op == OP_CHANNEL:
                cid, sid, topic = _channel(body)
                channels[cid] = (sid, topic)
            elif op == OP_METADATA:
                self._add_metadata(body)
            elif op == OP_CHUNK:
                self._scan_chunk(at, length, body, schemas, channels, counts)
            at += RECORD_HEAD + length
        self.channels = {cid: McapChannel(cid, topic, schemas.get(sid, ""))
                         for cid, (sid, topic) in channels.items()}
        self.message_counts = counts

    def _scan_chunk(self, at: int, length: int, body: memoryview, schemas: dict[int, str],
                    channels: dict[int, tuple[int, str]], counts: dict[int, int]) -> None:
        start, end, _size, crc = _CHUNK_FIXED.unpack_from(body, 0)
        self.has_crcs = self.has_crcs or crc != 0
        ids: set[int] = set()
        try:
            raw, _ = _uncompressed(body)
            if crc and zlib.crc32(raw) != crc:
                raise DamagedChunkError("CRC mismatch")
            for op, rec in _records(raw):
                if op == OP_SCHEMA:
                    sid, name = _schema_name(rec)
                    schemas[sid] = name
                elif op == OP_CHANNEL:
                    cid, sid, topic = _channel(rec)
                    channels[cid] = (sid, topic)
                elif op == OP_MESSAGE:
                    (cid,) = _U16.unpack_from(rec, 0)
                    ids.add(cid)
                    counts[cid] = counts.get(cid, 0) + 1
        except (DamagedChunkError, struct.error, UnicodeDecodeError):
            pass  # reported with its time range when the messages are read
        self.chunks.append(McapChunk(at, RECORD_HEAD + length, start, end, tuple(sorted(ids))))

    def read_chunk(self, chunk: McapChunk) -> list[tuple[int, int, memoryview]]:
        """``(log time ns, channel id, serialised message)`` of one chunk, in file order.

        Raises ``DamagedChunkError`` when the record is not a chunk, its CRC (if set) does not
        match, or its records cannot be decompressed or parsed.
        """
        self._f.seek(chunk.offset)
        record = self._f.read(chunk.length)
        if len(record) != chunk.length or record[0] != OP_CHUNK:
            raise DamagedChunkError("no chunk record at the indexed offset")
        (length,) = _U64.unpack_from(record, 1)
        if RECORD_HEAD + length != chunk.length:
            raise DamagedChunkError(f"chunk record length {length} differs from the index")
        raw, crc = _uncompressed(memoryview(record)[RECORD_HEAD:])
        if crc and zlib.crc32(raw) != crc:
            raise DamagedChunkError(f"CRC {zlib.crc32(raw):#010x} differs from the recorded "
                              f"{crc:#010x}")
        out = []
        try:
            for op, rec in _records(raw):
                if op == OP_MESSAGE:
                    cid, _seq, log_time, _pub = _MESSAGE_FIXED.unpack_from(rec, 0)
                    if cid not in self.channels:
                        raise DamagedChunkError(f"message of unknown channel {cid}")
                    out.append((log_time, cid, rec[_MESSAGE_FIXED.size:]))
        except struct.error as err:
            raise DamagedChunkError(f"cannot parse a record ({err})") from err
        return out

    def lost_times(self, chunk: McapChunk) -> dict[int, list[int]]:
        """Bag times (ns) by channel of a chunk's messages, from its MessageIndex records.

        The index records lie outside the chunk, so they usually survive its damage; ``{}``
        when the file has none or they cannot be parsed.
        """
        out: dict[int, list[int]] = {}
        for cid, offset in chunk.message_index_offsets.items():
            try:
                op, length = _read_head(self._f, offset)
                body = self._f.read(length)
                if op != OP_MESSAGE_INDEX or len(body) != length:
                    continue
                rec_cid, n = struct.unpack_from("<HI", body, 0)
                if rec_cid != cid or 6 + n > len(body):
                    continue
                out[cid] = [t for t, _ in struct.iter_unpack("<QQ", body[6:6 + n - n % 16])]
            except (BagError, struct.error):
                continue
        return out


def write_bag_crcs(bag: str | Path) -> int:
    """``write_crcs`` on every ``.mcap`` file of a bag directory (none for sqlite3 bags).

    Called by ``AtomicBagWriter`` after rosbags has closed the bag and before the bag is
    renamed into place, so every MCAP bag the package writes carries its CRCs. Returns the
    number of chunks patched.
    """
    return sum(write_crcs(p) for p in sorted(Path(bag).glob("*.mcap")))
