"""Replay a run log on Zenoh: the recorded fleet again, with its original timing (scaled).

Each MCAP topic (:mod:`mission_io.mcaplog.topics`) goes to the Zenoh key the live fleet uses
(:mod:`fleet.keys`), payload byte for byte:

- ``/fleet/<v>/status`` -> ``mtusp/fleet/<v>/status`` (the recorded status JSON)
- ``/events``           -> ``mtusp/events``
- ``/plan``             -> ``mtusp/plan`` (``{"version", "reason", "plan"}``)
- ``/mavlink/<v>``      -> ``mtusp/fleet/<v>/mavlink`` (the raw frame in the bridge's framing,
  :func:`fleet.mavframe.pack_mavlink`; only when asked for, it is not in the default set)

With ``liveliness=True`` the replay also holds each rover's liveliness token
``mtusp/fleet/<v>/alive`` as its bridge did: declared at a status with ``heartbeat_fresh``
true, released at one with it false and after the rover's last recorded status.

With ``answer_missions=True`` the replay also stands in for the bridges' mission service
``mtusp/fleet/<v>/mission``: it accepts every assignment (``AssignmentReply`` ok, one item per
waypoint plus home) without uploading anything, so a coordinator can run against the recording.

JSON payloads carry encoding ``application/json``; every sample carries as attachment the
recorded log time (little-endian int64 nanoseconds), so a subscriber can tell replayed time.
Messages go out in log-time order; message ``i`` is published at
``start + (t_i - t_0) / speed`` on the monotonic clock (never earlier), so a slow consumer
sees the recorded order and spacing, and ``speed=math.inf`` publishes as fast as possible.
"""

from __future__ import annotations

import base64
import json
import logging
import math
import os
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Iterable

from fleet import keys
from fleet.errors import FleetError
from fleet.zconfig import undeclare_all
from mission_io.mcaplog import LogRecord, iter_records, topics as log_topics
from mission_io.mcaplog.export import match_topics

log = logging.getLogger(__name__)

DEFAULT_TOPICS = (log_topics.ALL_STATUS, log_topics.EVENTS, log_topics.PLAN)
_STAMP = struct.Struct("<q")
_SLEEP_MIN_NS = 500_000  # closer than this to its time, a message goes out without sleeping


class ReplayError(FleetError, ValueError):
    """A replay that cannot start: bad speed, no matching topic, a topic with no Zenoh key."""


@dataclass(frozen=True)
class ReplayResult:
    """What a replay published: message counts per Zenoh key, the log span and the wall time."""

    messages: int
    per_key: dict[str, int] = field(default_factory=dict)
    log_span_s: float = 0.0
    wall_s: float = 0.0
    stopped: bool = False
    heard_keys: frozenset[str] = frozenset()
    """The keys that had a matching subscriber (Zenoh's matching status) while they were replayed:
    empty when nobody listened, however many messages went out."""

    @property
    def unheard_keys(self) -> list[str]:
        return sorted(set(self.per_key) - self.heard_keys)

    @property
    def speedup(self) -> float:
        """Recorded time per wall time (the achieved replay speed)."""
        return self.log_span_s / self.wall_s if self.wall_s > 0 else math.inf


def zenoh_key(topic: str) -> str:
    """The Zenoh key a recorded MCAP topic is replayed on; raises ReplayError if there is none."""
    if topic == log_topics.EVENTS:
        return keys.EVENTS
    if topic == log_topics.PLAN:
        return keys.PLAN
    parsed = log_topics.parse(topic)
    if parsed is not None and parsed.kind == log_topics.STATUS:
        return keys.status(parsed.vehicle)
    if parsed is not None and parsed.kind == log_topics.MAVLINK:
        return keys.mavlink(parsed.vehicle)
    raise ReplayError(f"topic {topic} has no Zenoh key to replay on "
                      "(replayable: /fleet/<v>/status, /events, /plan, /mavlink/<v>)")


def _status_vehicle(topic: str) -> str | None:
    """The vehicle of a ``/fleet/<v>/status`` topic, else None."""
    parsed = log_topics.parse(topic)
    return parsed.vehicle if parsed is not None and parsed.kind == log_topics.STATUS else None


def _payload(rec: LogRecord) -> tuple[bytes, bool]:
    """(payload, is_json) for a record."""
    parsed = log_topics.parse(rec.topic)
    if parsed is not None and parsed.kind == log_topics.MAVLINK:
        from fleet.mavframe import pack_mavlink

        msg = json.loads(rec.data)
        return pack_mavlink(msg["direction"], base64.b64decode(msg["data"]), rec.log_time_ns), False
    return rec.data, True


def choose_topics(path: str | os.PathLike[str], patterns: Iterable[str] | None) -> list[str]:
    """The log's replayable topics matching ``patterns`` (default :data:`DEFAULT_TOPICS`).

    A topic named exactly must be replayable (else ReplayError); a glob skips those that are not.
    """
    patterns = list(patterns) if patterns is not None else list(DEFAULT_TOPICS)
    if not patterns:
        raise ReplayError("replay: no topics given")
    chosen = []
    for topic in match_topics(path, patterns):
        if topic in patterns:
            zenoh_key(topic)  # named exactly: must be replayable
            chosen.append(topic)
        else:
            try:
                zenoh_key(topic)
                chosen.append(topic)
            except ReplayError:
                log.debug("replay: %s matches but has no Zenoh key; skipped", topic)
    if not chosen:
        raise ReplayError(f"replay: no replayable topic in {os.fspath(path)} matches {', '.join(patterns)}")
    return chosen


class _Pacer:
    """Holds each message back until its recorded time, scaled by ``speed``, has come."""

    def __init__(self, speed: float, stop: threading.Event | None) -> None:
        self.speed = speed
        self.stop = stop
        self.start_ns = time.monotonic_ns()
        self.t0_log_ns: int | None = None

    def wait_for(self, log_time_ns: int) -> bool:
        """Sleep until the message recorded at ``log_time_ns`` is due; False if told to stop."""
        if self.stop is not None and self.stop.is_set():
            return False
        if self.t0_log_ns is None:
            self.t0_log_ns = log_time_ns
        if math.isinf(self.speed):
            return True
        due = self.start_ns + int((log_time_ns - self.t0_log_ns) / self.speed)
        wait = due - time.monotonic_ns()
        if wait > _SLEEP_MIN_NS:
            if self.stop is not None:
                return not self.stop.wait(wait / 1e9)
            time.sleep(wait / 1e9)
        return True


class _Publishers:
    """One Zenoh publisher per key, declared on first use; counts what each published."""

    def __init__(self, session) -> None:
        self.session = session
        self._by_key: dict[str, object] = {}
        self._routes: dict[str, tuple[str, object]] = {}  # MCAP topic -> (Zenoh key, publisher)
        self.per_key: dict[str, int] = {}
        self.heard: set[str] = set()
        self._listeners: list = []

    def _declare(self, key: str):
        import zenoh

        pub = self.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)
        try:  # whether anybody subscribes: now, and whenever that changes while the replay runs
            self._listeners.append(pub.declare_matching_listener(
                lambda status, k=key: self.heard.add(k) if status.matching else None))
            if pub.matching_status.matching:
                self.heard.add(key)
        except Exception as exc:  # a zenoh without matching status: say nothing rather than lie
            log.debug("no matching status for %s: %s", key, exc)
            self.heard.add(key)
        return pub

    def put(self, rec: LogRecord) -> str:
        """Publish ``rec`` on its Zenoh key with its log time attached; returns the key."""
        import zenoh

        route = self._routes.get(rec.topic)
        if route is None:
            key = zenoh_key(rec.topic)
            pub = self._by_key.get(key)
            if pub is None:
                pub = self._by_key[key] = self._declare(key)
            route = self._routes[rec.topic] = (key, pub)
        key, pub = route
        payload, is_json = _payload(rec)
        stamp = _STAMP.pack(rec.log_time_ns)
        if is_json:
            pub.put(payload, encoding=zenoh.Encoding.APPLICATION_JSON, attachment=stamp)
        else:
            pub.put(payload, attachment=stamp)
        self.per_key[key] = self.per_key.get(key, 0) + 1
        return key

    def close(self) -> None:
        undeclare_all([*self._listeners, *self._by_key.values()])


def replay(
    path: str | os.PathLike[str],
    session,
    *,
    speed: float = 1.0,
    topics: Iterable[str] | None = None,
    stop: threading.Event | None = None,
    on_publish: Callable[[str, LogRecord], None] | None = None,
    liveliness: bool = False,
    answer_missions: bool = False,
) -> ReplayResult:
    """Publish the recorded messages of ``path`` on ``session`` (an open ``zenoh.Session``).

    :param speed: recorded seconds per wall second (2.0 = twice as fast; ``math.inf`` = no waiting).
    :param topics: MCAP topics or globs (default: every status, the events and the plans).
        A matching topic with no Zenoh key (``/fleet/<v>/fix``, ``/map``) raises ReplayError
        when named exactly; globs simply skip such topics.
    :param stop: set it to end the replay early (``ReplayResult.stopped`` then is True).
    :param on_publish: called with (zenoh key, record) after each put.
    :param liveliness: also hold the rovers' liveliness tokens (see the module doc).
    :param answer_missions: also accept mission assignments for the recorded rovers.
    """
    if not (isinstance(speed, (int, float)) and speed > 0):
        raise ReplayError(f"replay speed {speed!r} not understood: a number > 0 expected (inf: no waiting)")
    chosen = choose_topics(path, topics)
    publishers = _Publishers(session)
    tokens = _Tokens(session, path, chosen) if liveliness else None
    services = _MissionService(session, chosen) if answer_missions else None
    pacer = _Pacer(speed, stop)
    n, last_log, stopped = 0, 0, False
    try:
        for rec in iter_records(path, chosen):
            if not pacer.wait_for(rec.log_time_ns):
                stopped = True
                break
            key = publishers.put(rec)
            n += 1
            last_log = rec.log_time_ns
            if tokens is not None:
                tokens.after(rec)
            if on_publish is not None:
                on_publish(key, rec)
    finally:
        if tokens is not None:
            tokens.release_all()
        if services is not None:
            services.close()
        publishers.close()
    wall_s = (time.monotonic_ns() - pacer.start_ns) / 1e9
    span_s = (last_log - pacer.t0_log_ns) / 1e9 if pacer.t0_log_ns is not None else 0.0
    log.info("replayed %d messages of %s (%.1f s recorded) in %.2f s", n, os.fspath(path), span_s, wall_s)
    return ReplayResult(messages=n, per_key=publishers.per_key, log_span_s=span_s, wall_s=wall_s, stopped=stopped,
                        heard_keys=frozenset(publishers.heard))


class _MissionService:
    """Accepts mission assignments for the recorded rovers, as their bridges would after an upload."""

    def __init__(self, session, topics: list[str]) -> None:
        self.assignments: list = []
        self._queryables = []
        for topic in topics:
            v = _status_vehicle(topic)
            if v is not None:
                self._queryables.append(session.declare_queryable(keys.mission(v), lambda q, v=v: self._answer(v, q)))

    def _answer(self, vehicle: str, query) -> None:
        from fleet.records import Assignment, AssignmentReply

        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            try:
                a = Assignment.from_json(payload)
                self.assignments.append(a)
                reply = AssignmentReply(vehicle, a.plan_version, True, items=len(a.waypoints_xy) + 1,
                                        started=a.start)
            except ValueError as exc:
                reply = AssignmentReply(vehicle, -1, False, error=f"replay: {exc}")
            query.reply(query.key_expr, reply.to_json())
        except Exception as exc:  # never let a bad query kill the replay
            log.warning("replay: cannot answer the assignment for %s: %s", vehicle, exc)
        finally:
            query.drop()

    def close(self) -> None:
        undeclare_all(self._queryables)


class _Tokens:
    """The rovers' liveliness tokens during a replay, following the recorded heartbeat state."""

    def __init__(self, session, path, topics: list[str]) -> None:
        self._liveliness = session.liveliness()
        self._held: dict[str, object] = {}
        self._last: dict[str, tuple[int, int]] = {}  # vehicle -> (log time, sequence) of its last status
        status_topics = [t for t in topics if _status_vehicle(t) is not None]
        if status_topics:
            for rec in iter_records(path, status_topics):
                self._last[_status_vehicle(rec.topic)] = (rec.log_time_ns, rec.sequence)

    def after(self, rec: LogRecord) -> None:
        v = _status_vehicle(rec.topic)
        if v is None:
            return
        try:
            fresh = bool(json.loads(rec.data).get("heartbeat_fresh", True))
        except (ValueError, AttributeError):
            fresh = True
        if self._last.get(v) == (rec.log_time_ns, rec.sequence):
            fresh = False  # the bridge is gone after its last status
        if fresh and v not in self._held:
            self._held[v] = self._liveliness.declare_token(keys.alive(v))
        elif not fresh and v in self._held:
            self._undeclare(v)

    def _undeclare(self, v: str) -> None:
        undeclare_all([self._held.pop(v)])

    def release_all(self) -> None:
        for v in list(self._held):
            self._undeclare(v)


def replay_attachment_time_ns(attachment: bytes) -> int:
    """The recorded log time carried by a replayed sample's attachment."""
    if len(attachment) != _STAMP.size:
        raise ReplayError(f"replay attachment of {len(attachment)} bytes not understood: 8 expected")
    return _STAMP.unpack(attachment)[0]
