"""What a run log holds: topics, counts, duration, vehicles, plans and events."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from . import schemas
from .reader import iter_records, read_profile, read_summary
from .verify import require_whole


@dataclass(frozen=True)
class TopicInfo:
    topic: str
    schema_name: str
    message_count: int


@dataclass(frozen=True)
class PlanInfo:
    version: int
    reason: str
    log_time_ns: int
    vehicles: tuple[str, ...]
    makespan: float | None


@dataclass(frozen=True)
class EventInfo:
    log_time_ns: int
    kind: str
    fields: dict[str, Any]


@dataclass(frozen=True)
class LogInfo:
    path: str
    profile: str
    message_count: int
    chunk_count: int
    start_ns: int
    end_ns: int
    topics: tuple[TopicInfo, ...]
    vehicles: tuple[str, ...]
    plans: tuple[PlanInfo, ...]
    events: tuple[EventInfo, ...]

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9 if self.message_count else 0.0

    def event_counts(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for e in self.events:
            counts[e.kind] = counts.get(e.kind, 0) + 1
        return counts


def log_info(path: str | os.PathLike[str]) -> LogInfo:
    """Summarise a complete log (counts from its summary; plans and events read in full); a log
    whose bytes do not check out raises :class:`~mission_io.mcaplog.verify.LogDamagedError`."""
    require_whole(path)
    summary = read_summary(path)
    stats = summary.statistics
    topics = []
    for cid, ch in sorted(summary.channels.items(), key=lambda kv: kv[1].topic):
        schema = summary.schemas.get(ch.schema_id)
        topics.append(TopicInfo(ch.topic, schema.name if schema else "", stats.channel_message_counts.get(cid, 0)))
    vehicles = sorted({v for t in topics if (v := schemas.vehicle_of_topic(t.topic))})
    plans: list[PlanInfo] = []
    events: list[EventInfo] = []
    names = {t.topic for t in topics}
    wanted = [t for t in (schemas.TOPIC_PLAN, schemas.TOPIC_EVENTS) if t in names]
    if wanted:
        for rec in iter_records(path, wanted):
            msg = rec.decoded()
            if rec.topic == schemas.TOPIC_PLAN:
                plan = msg.get("plan", {}) if isinstance(msg, dict) else {}
                ids = tuple(str(v.get("id", "?")) for v in plan.get("vehicles", []) if isinstance(v, dict))
                objective = plan.get("objective") or {}
                makespan = objective.get("makespan") if isinstance(objective, dict) else None
                plans.append(PlanInfo(int(msg.get("version", -1)), str(msg.get("reason", "")),
                                      rec.log_time_ns, ids, makespan))
            else:
                fields = {k: v for k, v in msg.items() if k not in ("kind", "time_ns")}
                events.append(EventInfo(rec.log_time_ns, str(msg.get("kind", "")), fields))
    profile = read_profile(path)
    return LogInfo(
        path=os.fspath(path), profile=profile, message_count=stats.message_count,
        chunk_count=stats.chunk_count, start_ns=stats.message_start_time, end_ns=stats.message_end_time,
        topics=tuple(topics), vehicles=tuple(vehicles), plans=tuple(plans), events=tuple(events),
    )
