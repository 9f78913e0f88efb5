"""Reading a run log back: typed records in log-time order, decoded from their JSON."""

from __future__ import annotations

import base64
import json
import os
import struct
from dataclasses import dataclass
from typing import Any, Iterable, Iterator

from mcap.exceptions import McapError
from mcap.reader import make_reader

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
    """Every message of the log (or of ``topics``) in log-time order.

    Raises LogReadError for a file that is not a complete MCAP (for a killed run's file,
    run :func:`~mission_io.mcaplog.recover` first).
    """
    topic_list = None if topics is None else list(topics)
    with _open(path) as f:
        try:
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages(topics=topic_list, log_time_order=True):
                yield LogRecord(
                    topic=channel.topic,
                    log_time_ns=message.log_time,
                    publish_time_ns=message.publish_time,
                    sequence=message.sequence,
                    schema_name=schema.name if schema is not None else "",
                    message_encoding=channel.message_encoding,
                    data=message.data,
                )
        except (McapError, EOFError, ValueError, struct.error) as exc:
            if isinstance(exc, LogReadError):
                raise
            raise LogReadError(
                f"{os.fspath(path)} is not a readable MCAP file ({type(exc).__name__}: {exc}); "
                "if the run was killed, try `mtusp log recover`"
            ) from None


def read_summary(path: str | os.PathLike[str]):
    """The mcap Summary (schemas, channels, statistics, chunk indexes), or LogReadError."""
    with _open(path) as f:
        try:
            summary = make_reader(f).get_summary()
        except (McapError, EOFError, ValueError, OSError, struct.error) as exc:
            raise LogReadError(
                f"{os.fspath(path)} has no readable MCAP footer/summary ({type(exc).__name__}: {exc}); "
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
