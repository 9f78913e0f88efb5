"""RunLog: one MCAP file per run, every plan, status, fix, raw MAVLink frame and event.

Thread-safe (one lock around the mcap writer). Crash-safe: messages go into small
chunks that are closed and handed to the operating system as soon as they hold
``chunk_size`` bytes or ``flush_interval_s`` has passed since their first message
(a background thread flushes an idle log). A SIGKILLed run therefore loses at most
the chunk in progress; ``mtusp log recover`` makes the rest readable again.
"""

from __future__ import annotations

import base64
import json
import logging
import math
import os
import threading
import time
from typing import Any, BinaryIO

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from mtusp.document import Plan, PlanDocumentError

from . import schemas
from .errors import LogArgumentTypeError, LogClosedError, LogError

log = logging.getLogger(__name__)

PROFILE = "mtusp"
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
_NO_AUTO_CHUNK = 1 << 62  # the mcap writer never closes a chunk by itself; RunLog decides
_ZERO_COV = [0.0] * 9


def _default(obj: Any) -> Any:
    """numpy scalars and arrays (anything with ``tolist``) and tuples-like become JSON lists/numbers."""
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"{type(obj).__name__} is not JSON-serialisable")


def _finite(obj: Any) -> Any:
    """``obj`` with NaN and infinities replaced by None (JSON has no NaN; Foxglove rejects it)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _dumps(obj: Any) -> bytes:
    try:
        return json.dumps(obj, separators=(",", ":"), allow_nan=False, default=_default).encode()
    except ValueError:  # a NaN or infinity somewhere: log it as null rather than lose the message
        return json.dumps(_finite(json.loads(json.dumps(obj, default=_default))), separators=(",", ":"),
                          allow_nan=False).encode()


def _check_t_ns(t_ns: int | None) -> int:
    if t_ns is None:
        return time.time_ns()
    if isinstance(t_ns, bool) or not isinstance(t_ns, int) or t_ns < 0:
        raise LogError(f"t_ns={t_ns!r} not understood: integer nanoseconds >= 0 expected")
    return t_ns


def mavlink_header(raw: bytes) -> dict[str, int]:
    """Version, sequence, system, component and message id read from a raw frame's header.

    Unknown start bytes or a frame shorter than its header give ``version`` 0 and no ids.
    """
    n = len(raw)
    if n >= 10 and raw[0] == 0xFD:
        return {"version": 2, "seq": raw[4], "sysid": raw[5], "compid": raw[6],
                "msgid": raw[7] | (raw[8] << 8) | (raw[9] << 16)}
    if n >= 6 and raw[0] == 0xFE:
        return {"version": 1, "seq": raw[2], "sysid": raw[3], "compid": raw[4], "msgid": raw[5]}
    return {"version": 0}


class RunLog:
    """An MCAP run log. Use as a context manager or call :meth:`close`.

    :param path: the ``.mcap`` file to create (truncated if it exists).
    :param chunk_size: close a chunk once it holds this many uncompressed bytes.
    :param flush_interval_s: close a non-empty chunk at the latest this long after its first
        message (0 flushes after every message, slow but loses nothing).
    :param compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
    :param profile: the MCAP header profile.
    :param metadata: written as the ``mtusp`` metadata record (string keys and values).
    :param fsync: also ``os.fsync`` after every chunk (survives a power cut, costs a disk sync
        per chunk; without it a killed process loses nothing the OS already has).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        chunk_size: int = 64 * 1024,
        flush_interval_s: float = 1.0,
        compression: str = "zstd",
        profile: str = PROFILE,
        metadata: dict[str, str] | None = None,
        fsync: bool = False,
    ) -> None:
        if not isinstance(chunk_size, int) or chunk_size <= 0:
            raise LogError(f"chunk_size={chunk_size!r} not understood: a positive byte count expected")
        if not flush_interval_s >= 0:
            raise LogError(f"flush_interval_s={flush_interval_s!r} not understood: seconds >= 0 expected")
        if compression not in _COMPRESSION:
            raise LogError(f"compression={compression!r} not understood: one of {sorted(_COMPRESSION)}")
        self.path = os.fspath(path)
        self._fsync = bool(fsync)
        self._chunk_size = chunk_size
        self._flush_interval_ns = int(flush_interval_s * 1e9)
        self._lock = threading.Lock()
        self._stream: BinaryIO = open(self.path, "wb")
        try:
            self._writer = Writer(self._stream, chunk_size=_NO_AUTO_CHUNK, compression=_COMPRESSION[compression],
                                  enable_data_crcs=True)  # DataEnd's CRC: any changed byte shows (verify.py)
            self._writer.start(profile=profile, library=f"mtusp-runlog; {LIBRARY_IDENTIFIER}")
            meta = {"started_ns": str(time.time_ns()), "pid": str(os.getpid())}
            meta.update({str(k): str(v) for k, v in (metadata or {}).items()})
            self._writer.add_metadata("mtusp", meta)
            self._stream.flush()
        except BaseException:
            self._stream.close()
            raise
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._pending_bytes = 0
        self._pending_since_ns: int | None = None
        self._closed = False
        self.counts: dict[str, int] = {}
        self._stop = threading.Event()
        self._flusher: threading.Thread | None = None
        if self._flush_interval_ns > 0:
            self._flusher = threading.Thread(target=self._flush_loop, name="runlog-flush", daemon=True)
            self._flusher.start()

    # -- public writers -----------------------------------------------------------------

    def plan(self, plan: Plan | dict[str, Any], version: int, reason: str, t_ns: int | None = None,
             frame: Any = None) -> None:
        """Log a plan document on ``/plan`` with its version and the reason it was made.

        ``plan`` is a :class:`mtusp.document.Plan`, or its JSON (read, and refused naming
        the bad field, by ``Plan.from_json``). With a :class:`~mission_io.geodesy.GeoFrame`
        as ``frame``, the routes also go to ``/plan/geojson`` (``foxglove.GeoJSON``).
        """
        if isinstance(plan, dict):
            try:
                plan = Plan.from_json(plan)
            except PlanDocumentError as exc:
                raise LogError(str(exc)) from None
        if not isinstance(plan, Plan):
            raise LogError(f"plan of type {type(plan).__name__} not understood: an mtusp.document.Plan expected")
        if isinstance(version, bool) or not isinstance(version, int) or version < 0:
            raise LogError(f"plan version={version!r} not understood: an integer >= 0 expected")
        t = _check_t_ns(t_ns)
        self._write(schemas.TOPIC_PLAN, schemas.PLAN,
                    {"version": version, "reason": str(reason), "plan": plan.to_json()}, t)
        if frame is not None:
            from .geojson import plan_geojson

            self._write(schemas.TOPIC_PLAN_GEOJSON, schemas.GEOJSON,
                        {"geojson": _geojson_text(plan_geojson(plan, frame), "plan")}, t)

    def status(self, vehicle: str, status: dict[str, Any], t_ns: int | None = None) -> None:
        """Log a vehicle's status dict on ``/fleet/<vehicle>/status``."""
        if not isinstance(status, dict):
            raise LogError(f"status of type {type(status).__name__} not understood: a dict expected")
        topic = schemas.status_topic(vehicle)
        schema = None if topic in self._channels else schemas.status_schema(status)
        self._write(topic, schema, status, t_ns, schema_name=f"mtusp.FleetStatus.{vehicle}")

    def fix(self, vehicle: str, latitude_deg: float, longitude_deg: float, altitude_m: float,
            t_ns: int | None = None) -> None:
        """Log a position on ``/fleet/<vehicle>/fix`` as a ``foxglove.LocationFix``."""
        lat, lon, alt = float(latitude_deg), float(longitude_deg), float(altitude_m)
        if not -90.0 <= lat <= 90.0:
            raise LogError(f"latitude_deg={latitude_deg!r} not understood: -90..90 expected")
        if not -180.0 <= lon <= 180.0:
            raise LogError(f"longitude_deg={longitude_deg!r} not understood: -180..180 expected")
        t = _check_t_ns(t_ns)
        msg = {"timestamp": {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000}, "frame_id": vehicle,
               "latitude": lat, "longitude": lon, "altitude": alt,
               "position_covariance": _ZERO_COV, "position_covariance_type": 0}
        self._write(schemas.fix_topic(vehicle), schemas.LOCATION_FIX, msg, t)

    def mavlink(self, vehicle: str, direction: str, raw: bytes, t_ns: int | None = None) -> None:
        """Log one raw MAVLink frame on ``/mavlink/<vehicle>``, byte for byte (base64 in JSON)."""
        if direction not in ("rx", "tx"):
            raise LogError(f"direction={direction!r} not understood: 'rx' or 'tx' expected")
        if not isinstance(raw, (bytes, bytearray, memoryview)):
            raise LogError(f"raw of type {type(raw).__name__} not understood: bytes expected")
        raw = bytes(raw)
        msg = {"direction": direction, "data": base64.b64encode(raw).decode("ascii"), "length": len(raw)}
        msg.update(mavlink_header(raw))
        self._write(schemas.mavlink_topic(vehicle), schemas.MAVLINK_FRAME, msg, t_ns)

    def event(self, kind: str, t_ns: int | None = None, **fields: Any) -> None:
        """Log an event (``dropout``, ``replan``, ``upload``, ``coverage``...) on ``/events``."""
        if not isinstance(kind, str) or not kind:
            raise LogError(f"event kind={kind!r} not understood: a non-empty string expected")
        if "kind" in fields or "time_ns" in fields:
            raise LogError("event fields 'kind' and 'time_ns' are reserved")
        t = _check_t_ns(t_ns)
        # Same JSON as fleet.records.FleetEvent, so a replayed event parses on mtusp/events.
        self._write(schemas.TOPIC_EVENTS, schemas.EVENT, {"kind": kind, "time_ns": t, **fields}, t)

    def map(self, area: Any, cover: Any = None, frame: Any = None, t_ns: int | None = None) -> None:
        """Log the map on ``/map`` and the cover on ``/cover`` as ``foxglove.GeoJSON``.

        ``area`` and ``cover`` are GeoJSON in WGS84 (a dict or its JSON text), or, with a
        :class:`~mission_io.geodesy.GeoFrame` as ``frame``, map-frame boxes: a
        :class:`~mission_io.mcaplog.geojson.MapShapes` and ``CoverBox`` records (made from the
        planner's Area and Cover by :mod:`fleet.mapshapes`), converted by :mod:`mission_io.mcaplog.geojson`.
        """
        from . import geojson

        t = _check_t_ns(t_ns)
        if frame is not None and isinstance(area, geojson.MapShapes):
            area = geojson.area_geojson(area, frame)
            if cover is not None and not isinstance(cover, (dict, str)):
                cover = geojson.cover_geojson(cover, frame)
        self._write(schemas.TOPIC_MAP, schemas.GEOJSON, {"geojson": _geojson_text(area, "area")}, t)
        if cover is not None:
            self._write(schemas.TOPIC_COVER, schemas.GEOJSON, {"geojson": _geojson_text(cover, "cover")}, t)

    def grid(self, record: dict[str, Any], t_ns: int | None = None) -> None:
        """Log the occupancy grid the fleet plans on, on ``/map/grid`` (``mtusp.Grid``: :mod:`fleet.reproduce`)."""
        self._write(schemas.TOPIC_MAP_GRID, schemas.GRID, _record(record, "grid"), t_ns)

    def plan_request(self, record: dict[str, Any], t_ns: int | None = None) -> None:
        """Log what the planner was given for a plan, on ``/plan/request`` (``mtusp.PlanRequest``)."""
        self._write(schemas.TOPIC_PLAN_REQUEST, schemas.PLAN_REQUEST, _record(record, "plan request"), t_ns)

    def param_change(self, vehicle: str, name: str, old: float, new: float, t_ns: int | None = None) -> None:
        """Log an autopilot parameter the run set on ``vehicle``, on ``/params`` (``mtusp.ParamChange``)."""
        self._write(schemas.TOPIC_PARAMS, schemas.PARAM_CHANGE,
                    {"vehicle": vehicle, "name": name, "old": old, "new": new}, t_ns)

    def layer(self, layer: Any, t_ns: int | None = None) -> None:
        """Log one message of a live layer (a :class:`~mission_io.mcaplog.layers.LayerMessage`: a
        ``foxglove.Grid``, ``SceneUpdate``, ``PoseInFrame``, ``FrameTransform`` or ``Log``)."""
        self.json(layer.topic, dict(layer.schema), layer.message, t_ns)

    def json(self, topic: str, schema: dict[str, Any], message: dict[str, Any], t_ns: int | None = None) -> None:
        """Log any JSON message on ``topic`` with its JSON Schema (``schema["title"]`` names it)."""
        if not topic.startswith("/"):
            raise LogError(f"topic {topic!r} not understood: it must start with '/'")
        self._write(topic, schema, message, t_ns)

    def flush(self) -> None:
        """Close the chunk in progress and hand everything to the operating system."""
        with self._lock:
            self._check_open()
            self._flush_locked()

    def close(self) -> None:
        """Write the summary and footer; the file is then a complete, indexed MCAP. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._stop.set()
        if self._flusher is not None:
            self._flusher.join(timeout=5.0)
        with self._lock:
            try:
                self._writer.finish()
            finally:
                self._stream.close()
        log.debug("closed %s: %s", self.path, self.counts)

    @property
    def closed(self) -> bool:
        return self._closed

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals ------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise LogClosedError(f"run log {self.path} is closed")

    def _channel(self, topic: str, schema: dict[str, Any] | None, schema_name: str | None) -> int:
        cid = self._channels.get(topic)
        if cid is not None:
            return cid
        if schema is None:
            raise LogError(f"no schema for new topic {topic}")
        name = schema_name or schema["title"]
        sid = self._schemas.get(name)
        if sid is None:
            sid = self._writer.register_schema(name=schema["title"], encoding=schemas.SCHEMA_ENCODING,
                                               data=_dumps(schema))
            self._schemas[name] = sid
        cid = self._writer.register_channel(topic=topic, message_encoding=schemas.MESSAGE_ENCODING, schema_id=sid)
        self._channels[topic] = cid
        self._sequence[cid] = 0
        return cid

    def _write(self, topic: str, schema: dict[str, Any] | None, message: dict[str, Any], t_ns: int | None,
               schema_name: str | None = None) -> None:
        t = _check_t_ns(t_ns)
        try:
            data = _dumps(message)
        except (TypeError, ValueError) as exc:
            raise LogError(f"message for {topic} is not JSON-serialisable: {exc}") from None
        with self._lock:
            self._check_open()
            cid = self._channel(topic, schema, schema_name)
            seq = self._sequence[cid] = self._sequence[cid] + 1
            self._writer.add_message(channel_id=cid, log_time=t, data=data, publish_time=t, sequence=seq)
            self.counts[topic] = self.counts.get(topic, 0) + 1
            self._pending_bytes += len(data) + 40
            now = time.monotonic_ns()
            if self._pending_since_ns is None:
                self._pending_since_ns = now
            if (self._pending_bytes >= self._chunk_size
                    or now - self._pending_since_ns >= self._flush_interval_ns):
                self._flush_locked()

    def _flush_locked(self) -> None:
        if self._pending_since_ns is None:
            return
        self._writer.flush()  # closes the chunk, writes it and its message index, flushes the file
        if self._fsync:
            os.fsync(self._stream.fileno())
        self._pending_bytes = 0
        self._pending_since_ns = None

    def _flush_loop(self) -> None:
        interval_s = self._flush_interval_ns / 1e9
        while not self._stop.wait(interval_s / 2):
            with self._lock:
                if self._closed:
                    return
                since = self._pending_since_ns
                if since is not None and time.monotonic_ns() - since >= self._flush_interval_ns:
                    self._flush_locked()


def _record(record: Any, what: str) -> dict[str, Any]:
    if not isinstance(record, dict):
        raise LogArgumentTypeError(f"{what} record of type {type(record).__name__} not understood: a dict expected")
    return record


def _geojson_text(value: dict[str, Any] | str, what: str) -> str:
    if isinstance(value, str):
        try:
            obj = json.loads(value)
        except json.JSONDecodeError as exc:
            raise LogError(f"{what} GeoJSON text not understood: {exc}") from None
    elif isinstance(value, dict):
        obj = value
    else:
        raise LogArgumentTypeError(f"{what} of type {type(value).__name__} not understood: GeoJSON dict or text "
                                   "expected (or map-frame boxes, mission_io.mcaplog.geojson.MapShapes and "
                                   "CoverBox, with frame=GeoFrame(...))")
    if not isinstance(obj, dict) or "type" not in obj:
        raise LogError(f"{what} GeoJSON not understood: an object with a 'type' expected")
    return json.dumps(obj, separators=(",", ":"))
