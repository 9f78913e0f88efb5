"""Reading a run log back: typed records in log-time order, decoded from their JSON."""

from __future__ import annotations

import base64
import bisect
import json
import os
import struct
from dataclasses import dataclass
from typing import Any, Iterable, Iterator

from mcap.exceptions import McapError
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import get_chunk_data_stream

from .errors import LogReadError


@dataclass(frozen=True)
class LogRecord:
    """One message of a run log. ``data`` is the message's bytes exactly as stored."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    schema_name: str
    message_encoding: str
    data: bytes

    def decoded(self) -> Any:
        """The message decoded from JSON (every mtusp channel is JSON)."""
        if self.message_encoding != "json":
            raise LogReadError(f"{self.topic}: message encoding {self.message_encoding!r} is not json")
        try:
            return json.loads(self.data)
        except ValueError as exc:
            raise LogReadError(f"{self.topic} message {self.sequence}: not JSON: {exc}") from None

    def mavlink_bytes(self) -> bytes:
        """The raw MAVLink frame of a ``/mavlink/<vehicle>`` record, byte for byte."""
        msg = self.decoded()
        try:
            return base64.b64decode(msg["data"], validate=True)
        except (KeyError, TypeError, ValueError) as exc:
            raise LogReadError(f"{self.topic} message {self.sequence}: no raw frame: {exc}") from None


def _open(path: str | os.PathLike[str]):
    try:
        return open(path, "rb")
    except OSError as exc:
        raise LogReadError(f"cannot open log {os.fspath(path)}: {exc.strerror}") from None


def iter_records(path: str | os.PathLike[str], topics: Iterable[str] | None = None) -> Iterator[LogRecord]:
    """Every message of the log (or of ``topics``) in log-time order (ties: file order).

    Reads the chunks the summary's chunk index names, only those holding a wanted channel,
    in order of their first log time, and merges them exactly: a message is yielded once no
    later chunk can hold an earlier one. Raises LogReadError for a file that is not a
    complete MCAP (for a killed run's file, run :func:`~mission_io.mcaplog.recover` first).
    """
    wanted_topics = None if topics is None else set(topics)
    with _open(path) as f:
        try:
            summary = make_reader(f).get_summary()
            if summary is None or not summary.chunk_indexes:
                yield from _iter_unindexed(f, wanted_topics)
                return
            yield from _iter_chunks(f, summary, wanted_topics)
        except (McapError, EOFError, ValueError, struct.error) as exc:
            if isinstance(exc, LogReadError):
                raise
            raise LogReadError(
                f"{os.fspath(path)} is not a readable MCAP file ({type(exc).__name__}); "
                "if the run was killed, try `mtusp log recover`"
            ) from None


_MSG_HEAD = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


def _iter_chunks(f, summary, wanted_topics: set[str] | None) -> Iterator[LogRecord]:
    meta = {}
    for cid, ch in summary.channels.items():
        if wanted_topics is None or ch.topic in wanted_topics:
            schema = summary.schemas.get(ch.schema_id)
            meta[cid] = (ch.topic, schema.name if schema is not None else "", ch.message_encoding)
    if not meta:
        return
    chunks = [c for c in summary.chunk_indexes
              if not c.message_index_offsets or any(cid in meta for cid in c.message_index_offsets)]
    chunks.sort(key=lambda c: (c.message_start_time, c.chunk_start_offset))
    buffer: list[tuple[int, int, int, int, int, int, bytes]] = []
    for i, index in enumerate(chunks):
        data, size = _chunk_data(f, index.chunk_start_offset)
        pos, k = 0, 0
        while pos + 9 <= size:
            opcode = data[pos]
            (length,) = struct.unpack_from("<Q", data, pos + 1)
            body = pos + 9
            if opcode == Opcode.MESSAGE:
                cid, seq, log_time, publish_time = _MSG_HEAD.unpack_from(data, body)
                if cid in meta:
                    buffer.append((log_time, index.chunk_start_offset, k, cid, seq, publish_time,
                                   data[body + _MSG_HEAD.size: body + length]))
                k += 1
            pos = body + length
        next_start = chunks[i + 1].message_start_time if i + 1 < len(chunks) else None
        buffer.sort(key=lambda m: m[:3])
        cut = len(buffer) if next_start is None else bisect.bisect_left(buffer, next_start, key=lambda m: m[0])
        for log_time, _, _, cid, seq, publish_time, payload in buffer[:cut]:
            topic, schema_name, encoding = meta[cid]
            yield LogRecord(topic, log_time, publish_time, seq, schema_name, encoding, payload)
        del buffer[:cut]


def _chunk_data(f, offset: int) -> tuple[bytes, int]:
    """The records of the chunk at ``offset``, CRC checked; a damaged chunk is a LogReadError."""
    f.seek(offset + 9)  # past the chunk record's opcode and length
    try:
        stream, size = get_chunk_data_stream(Chunk.read(ReadDataStream(f)), validate_crc=True)
    except Exception as exc:  # zstd and lz4 raise their own errors on damaged data
        raise LogReadError(f"{getattr(f, 'name', 'the log')} is damaged: the chunk at byte {offset} does not check "
                           f"out ({type(exc).__name__}); `mtusp log info` says where") from None
    return stream.read(size), size


def _iter_unindexed(f, wanted_topics: set[str] | None) -> Iterator[LogRecord]:
    f.seek(0)
    topic_list = None if wanted_topics is None else sorted(wanted_topics)
    for schema, channel, message in make_reader(f).iter_messages(topics=topic_list, log_time_order=True):
        yield LogRecord(channel.topic, message.log_time, message.publish_time, message.sequence,
                        schema.name if schema is not None else "", channel.message_encoding, message.data)


def read_summary(path: str | os.PathLike[str]):
    """The mcap Summary (schemas, channels, statistics, chunk indexes), or LogReadError."""
    with _open(path) as f:
        try:
            summary = make_reader(f).get_summary()
        except (McapError, EOFError, ValueError, OSError, struct.error) as exc:
            raise LogReadError(
                f"{os.fspath(path)} has no readable MCAP footer/summary ({type(exc).__name__}); "
                "if the run was killed, try `mtusp log recover`"
            ) from None
    if summary is None or summary.statistics is None:
        raise LogReadError(f"{os.fspath(path)} has no summary section with statistics")
    return summary


def read_profile(path: str | os.PathLike[str]) -> str:
    """The MCAP header's profile (``mtusp`` for our run logs)."""
    with _open(path) as f:
        try:
            return make_reader(f).get_header().profile
        except (McapError, EOFError, ValueError, struct.error) as exc:
            raise LogReadError(f"{os.fspath(path)} has no readable MCAP header ({exc})") from None


def utc_text(ns: int) -> str:
    """A log time (ns since the epoch) as ``YYYY-MM-DD HH:MM:SS.mmm``, UTC."""
    import datetime

    return datetime.datetime.fromtimestamp(ns / 1e9, datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3]
