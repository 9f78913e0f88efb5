"""Recovering a killed run's log: every complete chunk, rewritten as a complete MCAP file.

A run killed with SIGKILL leaves an MCAP file with no summary and no footer, which the
``mcap`` reader cannot open. :func:`recover` streams the file record by record (a record is
an opcode byte, a little-endian u64 length and that many bytes), parses each complete record
with mcap's own record classes, checks each chunk's CRC, and stops at the first record that
is cut short or does not check out. Schemas, channels, messages, metadata and attachments
before that point are written to a new file with a summary and footer.
"""

from __future__ import annotations

import io
import logging
import os
import struct
import zlib
from dataclasses import dataclass

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

from .errors import RecoverError

log = logging.getLogger(__name__)

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
RECORD_HEAD = struct.Struct("<BQ")
_MAX_RECORD = 4 * 2**30


@dataclass(frozen=True)
class RecoverResult:
    """What :func:`recover` kept and dropped.

    ``complete`` is True when the input already had its footer (nothing was lost);
    ``dropped_bytes`` counts the bytes after the last complete record (the chunk in progress).
    """

    messages: int
    chunks: int
    channels: int
    schemas: int
    dropped_bytes: int
    complete: bool
    stop_reason: str


def read_records(f: io.BufferedReader):
    """(opcode, body, end offset) of each complete record; returns the reason it stopped."""
    while True:
        head = f.read(RECORD_HEAD.size)
        if len(head) < RECORD_HEAD.size:
            return "end of file" if not head else "record header cut short"
        opcode, length = RECORD_HEAD.unpack(head)
        if length > _MAX_RECORD:
            return f"record length {length} implausible (garbage after the last record)"
        body = f.read(length)
        if len(body) < length:
            return f"{record_name(opcode)} record cut short ({len(body)} of {length} bytes)"
        yield opcode, body, f.tell()
        if opcode == Opcode.FOOTER:
            return "footer"


def record_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name
    except ValueError:
        return f"opcode 0x{opcode:02x}"


def recover(broken: str | os.PathLike[str], fixed: str | os.PathLike[str]) -> RecoverResult:
    """Write to ``fixed`` a complete MCAP file holding every complete chunk of ``broken``.

    Raises RecoverError if ``broken`` does not start with the MCAP magic and header, or if
    ``fixed`` is the same file as ``broken``.
    """
    src, dst = os.fspath(broken), os.fspath(fixed)
    if os.path.exists(dst) and os.path.exists(src) and os.path.samefile(src, dst):
        raise RecoverError(f"recover {src}: the fixed file must not be the broken file")
    try:
        f = open(src, "rb")
    except OSError as exc:
        raise RecoverError(f"cannot open {src}: {exc.strerror}") from None
    with f:
        size = os.fstat(f.fileno()).st_size
        if f.read(len(MAGIC)) != MAGIC:
            raise RecoverError(f"{src} is not an MCAP file (no MCAP magic at its start)")
        return _rewrite(f, size, src, dst)


class _Copier:
    """Copies the broken file's records into ``out``, renumbering schemas and channels.

    A channel is registered in the fixed file only with its first message, so a channel whose
    messages were all lost does not appear.
    """

    def __init__(self, out: Writer, src: str) -> None:
        self.out, self.src = out, src
        self.schema_ids: dict[int, int] = {}  # id in the broken file -> id in the fixed one
        self.channel_ids: dict[int, int] = {}
        self.pending_channels: dict[int, Channel] = {}
        self.messages = self.chunks = 0
        self.complete = False

    def take(self, record) -> None:
        if isinstance(record, Schema):
            if record.id not in self.schema_ids:
                self.schema_ids[record.id] = self.out.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel):
            self.pending_channels.setdefault(record.id, record)
        elif isinstance(record, Message):
            cid = self.channel_ids.get(record.channel_id)
            if cid is None:
                ch = self.pending_channels.get(record.channel_id)
                if ch is None:
                    log.warning("%s: message on unknown channel %d dropped", self.src, record.channel_id)
                    return
                sid = self.schema_ids.get(ch.schema_id, 0)
                cid = self.channel_ids[record.channel_id] = self.out.register_channel(
                    ch.topic, ch.message_encoding, sid, dict(ch.metadata))
            self.out.add_message(cid, record.log_time, record.data, record.publish_time, record.sequence)
            self.messages += 1

    def copy(self, opcode: int, body: bytes) -> None:
        """Copy one top-level record (raises on one that does not parse or check out)."""
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.CHUNK:
            for record in chunk_records(Chunk.read(stream)):
                self.take(record)
            self.out.flush()  # one chunk out per chunk in: the fixed file keeps the chunking
            self.chunks += 1
        elif opcode == Opcode.SCHEMA:
            self.take(Schema.read(stream))
        elif opcode == Opcode.CHANNEL:
            self.take(Channel.read(stream))
        elif opcode == Opcode.MESSAGE:
            self.take(Message.read(stream, len(body)))
        elif opcode == Opcode.METADATA:
            md = Metadata.read(stream)
            self.out.add_metadata(md.name, dict(md.metadata))
        elif opcode == Opcode.ATTACHMENT:
            at = Attachment.read(stream)
            self.out.add_attachment(at.create_time, at.log_time, at.name, at.media_type, at.data)
        elif opcode in (Opcode.DATA_END, Opcode.FOOTER):
            self.complete = opcode == Opcode.FOOTER or self.complete
        # message indexes, chunk indexes, statistics, summary offsets: rebuilt by the writer


def _rewrite(f: io.BufferedReader, size: int, src: str, dst: str) -> RecoverResult:
    records = read_records(f)
    try:
        opcode, body, good_end = next(records)
    except StopIteration as stop:
        raise RecoverError(f"{src} holds no complete MCAP header ({stop.value})") from None
    if opcode != Opcode.HEADER:
        raise RecoverError(f"{src}: first record is {record_name(opcode)}, not a Header")
    header = Header.read(ReadDataStream(io.BytesIO(body)))
    out = Writer(dst, compression=CompressionType.ZSTD)
    out.start(profile=header.profile, library=header.library)
    copier = _Copier(out, src)
    try:
        while True:
            try:
                opcode, body, end = next(records)
            except StopIteration as stop:
                reason = stop.value or "end of file"
                break
            try:
                copier.copy(opcode, body)
            except (McapError, struct.error, ValueError, EOFError, zlib.error) as exc:
                reason = f"{record_name(opcode)} record at offset {good_end} unreadable ({type(exc).__name__}: {exc})"
                break
            good_end = end
    finally:
        out.finish()
    dropped = 0 if copier.complete else max(0, size - good_end)
    log.info("recovered %s -> %s: %d messages in %d chunks; stopped at %s; %d bytes dropped",
             src, dst, copier.messages, copier.chunks, reason, dropped)
    return RecoverResult(messages=copier.messages, chunks=copier.chunks, channels=len(copier.channel_ids),
                         schemas=len(copier.schema_ids), dropped_bytes=dropped, complete=copier.complete,
                         stop_reason=reason)


def chunk_records(chunk: Chunk):
    """The records inside a chunk, all of them or none (a CRC mismatch or cut raises)."""
    try:
        return breakup_chunk(chunk, validate_crc=True)
    except Exception as exc:  # zstd/lz4 raise their own error types on corrupt data
        if isinstance(exc, (McapError, struct.error, ValueError, EOFError)):
            raise
        raise McapError(f"chunk does not decompress: {exc}") from None
