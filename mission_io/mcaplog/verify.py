"""Is a run log whole? Every record's framing, every chunk's CRC, the data section's and the
summary's CRCs, and the message count against the summary's, in one pass over the file.

A flipped byte inside a chunk fails its CRC (or its decompression); one in a record's length
breaks the framing; one in a chunk's opcode hides the chunk, which the data section's CRC (logs
written since it is kept) or the message count then shows; one in the summary fails the summary
CRC. :func:`check_log` returns a :class:`LogDamage` naming where, and the last good message
before it, or None for a whole file. ``mtusp log info`` and ``log export`` refuse a damaged log
with that text; ``mtusp log recover`` keeps what comes before the damage.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from dataclasses import dataclass

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Statistics
from mcap.stream_reader import get_chunk_data_stream

from .errors import LogReadError
from .reader import utc_text
from .recover import MAGIC, RECORD_HEAD, read_records, record_name


@dataclass(frozen=True)
class GoodRecord:
    """The last message read whole before the damage."""

    topic: str
    sequence: int
    log_time_ns: int


@dataclass(frozen=True)
class LogDamage:
    """Where a log is damaged (``offset``: byte offset of the record, None when it cannot be told),
    what is wrong, and how much before it is whole."""

    path: str
    offset: int | None
    what: str
    messages_before: int
    last_good: GoodRecord | None
    unfinished: bool = False
    """The file ends before its footer: a run that was killed or crashed, not changed bytes."""

    def describe(self) -> str:
        where = f" at byte {self.offset}" if self.offset is not None else ""
        if self.unfinished:
            return (f"{self.path} ends{where} without its footer: the run that wrote it was killed or crashed "
                    f"({self.what}); {self.messages_before} messages before it are whole; "
                    f"`mtusp log recover {self.path} FIXED.mcap` keeps those")
        good = (f"the last good record before it is {self.last_good.topic} #{self.last_good.sequence} "
                f"at {utc_text(self.last_good.log_time_ns)} UTC" if self.last_good is not None else
                "no message before it is whole")
        return (f"{self.path} is damaged{where}: {self.what}; {self.messages_before} messages before it are "
                f"whole, {good}; `mtusp log recover {self.path} FIXED.mcap` keeps those")


_MSG_HEAD = struct.Struct("<HIQ")  # a message's channel id, sequence, log time


class LogDamagedError(LogReadError):
    """A log whose bytes do not check out (:class:`LogDamage` in ``damage``)."""

    def __init__(self, damage: LogDamage) -> None:
        super().__init__(damage.describe())
        self.damage = damage


class _Scan:
    """What has been read whole so far."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.topics: dict[int, str] = {}
        self.messages = 0
        self.last_ids: tuple[int, int, int] | None = None  # channel id, sequence, log time
        self.statistics: Statistics | None = None

    def take_chunk(self, chunk: Chunk) -> dict[int, list[tuple[int, int]]]:
        """Read a chunk's records (CRC checked); its messages' (log time, offset) per channel, what
        the message indexes after it must say."""
        stream, size = get_chunk_data_stream(chunk, validate_crc=True)
        data = stream.read(size)
        if size != chunk.uncompressed_size:
            raise ValueError(f"{size} bytes uncompressed where the chunk says {chunk.uncompressed_size}")
        index: dict[int, list[tuple[int, int]]] = {}
        pos = 0
        while pos < size:
            if pos + RECORD_HEAD.size > size:
                raise ValueError(f"a record header cut short at {pos} of {size} bytes")
            opcode, length = RECORD_HEAD.unpack_from(data, pos)
            body = pos + RECORD_HEAD.size
            if body + length > size:
                raise ValueError(f"a {record_name(opcode)} record runs past the chunk's end")
            if opcode == Opcode.MESSAGE:
                cid, seq, log_time = _MSG_HEAD.unpack_from(data, body)
                self.messages += 1
                self.last_ids = (cid, seq, log_time)
                index.setdefault(cid, []).append((log_time, pos))
            elif opcode == Opcode.CHANNEL:
                self.take(Channel.read(ReadDataStream(io.BytesIO(data[body:body + length]))))
            pos = body + length
        times = [t for entries in index.values() for t, _ in entries]
        if times and (min(times), max(times)) != (chunk.message_start_time, chunk.message_end_time):
            raise ValueError("the chunk's message start or end time is not its messages'")
        return index

    def take(self, record) -> None:
        if isinstance(record, Channel):
            self.topics[record.id] = record.topic
        elif isinstance(record, Message):
            self.messages += 1
            self.last_ids = (record.channel_id, record.sequence, record.log_time)

    def damage(self, offset: int | None, what: str, unfinished: bool = False) -> LogDamage:
        last = None
        if self.last_ids is not None:
            cid, seq, log_time = self.last_ids
            last = GoodRecord(self.topics.get(cid, f"channel {cid}"), seq, log_time)
        return LogDamage(self.path, offset, what, self.messages, last, unfinished)


def check_log(path: str | os.PathLike[str]) -> LogDamage | None:
    """The first damage found in the log at ``path``, or None when every check passes."""
    name = os.fspath(path)
    try:
        f = open(name, "rb")
    except OSError as exc:
        raise LogReadError(f"cannot open log {name}: {exc.strerror}") from None
    with f:
        scan = _Scan(name)
        if f.read(len(MAGIC)) != MAGIC:
            return scan.damage(0, "no MCAP magic at its start (not an MCAP file)")
        return _check_records(f, scan)


def _check_records(f: io.BufferedReader, scan: _Scan) -> LogDamage | None:
    data_crc = zlib.crc32(MAGIC)
    summary_crc: int | None = None  # from the DataEnd on
    chunks = 0
    index: dict[int, list[tuple[int, int]]] = {}  # of the last chunk, for its message indexes
    records = read_records(f)
    while True:
        start = f.tell()
        try:
            opcode, body, _end = next(records)
        except StopIteration as stop:
            return scan.damage(start, str(stop.value), unfinished=True)
        head = RECORD_HEAD.pack(opcode, len(body))
        stream = ReadDataStream(io.BytesIO(body))
        try:
            if opcode == Opcode.FOOTER:
                return _check_footer(scan, Footer.read(stream), summary_crc, head + body[:16], start)
            if summary_crc is not None:
                summary_crc = zlib.crc32(head + body, summary_crc)
                if opcode == Opcode.STATISTICS:
                    scan.statistics = Statistics.read(stream)
                continue
            if opcode == Opcode.DATA_END:
                expected = DataEnd.read(stream).data_section_crc
                if expected and expected != data_crc:
                    return scan.damage(None, "the data section fails its CRC check (a byte outside the chunks' "
                                             "messages, or a chunk's record header, changed)")
                summary_crc = 0  # the summary section starts after the DataEnd
                continue
            data_crc = zlib.crc32(head + body, data_crc)
            if opcode == Opcode.CHUNK:
                chunks += 1
                chunk = Chunk.read(stream)
                _check_chunk_length(chunk, body)
                index = scan.take_chunk(chunk)
            elif opcode == Opcode.MESSAGE_INDEX:
                channel_id, entries = _message_index(body)
                if sorted(entries) != sorted(index.get(channel_id, [])):
                    raise ValueError(f"the message index of channel {channel_id} does not match chunk {chunks}")
            elif opcode == Opcode.CHANNEL:
                scan.take(Channel.read(stream))
            elif opcode == Opcode.MESSAGE:
                scan.take(Message.read(stream, len(body)))
        except Exception as exc:  # mcap, struct, zstd, lz4: each has its own error for bad bytes
            what = f"chunk {chunks}" if opcode == Opcode.CHUNK else f"a {record_name(opcode)} record"
            return scan.damage(start, f"{what} does not check out ({type(exc).__name__}: {exc})")


_INDEX_HEAD = struct.Struct("<HI")  # a message index's channel id, records length
_INDEX_ENTRY = struct.Struct("<QQ")  # log time, offset


def _message_index(body: bytes) -> tuple[int, list[tuple[int, int]]]:
    """A MessageIndex record's channel id and (log time, offset) entries: what ``MessageIndex.read``
    gives, unpacked at once (it reads each field on its own: two thirds of a whole check's time)."""
    channel_id, length = _INDEX_HEAD.unpack_from(body)
    entries = body[_INDEX_HEAD.size:_INDEX_HEAD.size + length]
    if len(entries) != length or length % _INDEX_ENTRY.size:
        raise ValueError(f"its records length {length} does not fit the record's {len(body)} bytes")
    return channel_id, list(_INDEX_ENTRY.iter_unpack(entries))


def _check_chunk_length(chunk: Chunk, body: bytes) -> None:
    """The chunk's records length field and the record's own length must agree with its data."""
    fixed = 8 + 8 + 8 + 4 + 4 + len(chunk.compression.encode())  # times, size, crc, compression
    (records_length,) = struct.unpack_from("<Q", body, fixed)
    if records_length != len(chunk.data) or fixed + 8 + records_length != len(body):
        raise ValueError(f"its records length {records_length} does not fit the record's {len(body)} bytes")


def _check_footer(scan: _Scan, footer: Footer, summary_crc: int | None, footer_head: bytes,
                  offset: int) -> LogDamage | None:
    if summary_crc is None:
        return scan.damage(offset, "a footer without the end of the data section before it")
    if footer.summary_crc:
        crc = zlib.crc32(footer_head, summary_crc)
        if crc != footer.summary_crc:
            return scan.damage(footer.summary_start, "the summary (index, statistics) fails its CRC check")
    if scan.statistics is not None and scan.statistics.message_count != scan.messages:
        return scan.damage(None, f"it holds {scan.messages} readable messages where its summary counts "
                                 f"{scan.statistics.message_count} (a record was hidden by a changed byte)")
    return None


def require_whole(path: str | os.PathLike[str]) -> None:
    """Raise :class:`LogDamagedError` unless the log at ``path`` checks out."""
    damage = check_log(path)
    if damage is not None:
        raise LogDamagedError(damage)
