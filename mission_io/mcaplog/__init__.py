"""MCAP run logs: one file per run with every plan, status, fix, raw MAVLink frame and event.

Write with :class:`RunLog`; read with any MCAP reader (every channel is JSON with a JSON
Schema, positions are ``foxglove.LocationFix``), or with :func:`iter_records`,
:func:`log_info`, :func:`export_topic`; check that every byte is whole with :func:`check_log`;
repair a killed run's file with :func:`recover`.
"""

from __future__ import annotations

from .errors import LogClosedError, LogError, LogReadError, RecoverError
from .export import export_topic, flatten
from .info import EventInfo, LogInfo, PlanInfo, TopicInfo, log_info
from .reader import LogRecord, iter_records, read_summary
from .recover import RecoverResult, recover
from .separation import PairSeparation, SeparationReport, measure_separation
from .verify import LogDamage, LogDamagedError, check_log
from .writer import RunLog, mavlink_header

__all__ = [
    "EventInfo",
    "LogDamage",
    "LogDamagedError",
    "check_log",
    "LogInfo",
    "LogRecord",
    "PairSeparation",
    "SeparationReport",
    "measure_separation",
    "PlanInfo",
    "RecoverResult",
    "TopicInfo",
    "export_topic",
    "flatten",
    "iter_records",
    "log_info",
    "read_summary",
    "recover",
    "LogClosedError",
    "LogError",
    "LogReadError",
    "RecoverError",
    "RunLog",
    "mavlink_header",
]
