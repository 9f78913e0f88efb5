"""Exporting topics of a run log as CSV or JSON Lines, JSON fields flattened into columns.

Nested objects become dotted columns (``timestamp.sec``); lists stay lists in JSON Lines and
become JSON text in CSV. Every row starts with ``topic``, ``log_time_ns`` and ``sequence``.
``pandas.read_csv(f)`` or ``pandas.read_json(f, lines=True)`` loads the result.
"""

from __future__ import annotations

import csv
import fnmatch
import json
import os
from typing import Any, Iterable, Iterator, TextIO

from .errors import LogReadError
from .reader import iter_records, read_summary
from .verify import require_whole

FORMATS = ("csv", "json")
_LEAD = ("topic", "log_time_ns", "sequence")


def flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}, "c": [1, 2]}`` -> ``{"a.b": 1, "c": [1, 2]}``; a non-object is ``{"value": obj}``."""
    if not isinstance(obj, dict):
        return {prefix or "value": obj}
    out: dict[str, Any] = {}
    for key, value in obj.items():
        name = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and value:
            out.update(flatten(value, name))
        else:
            out[name] = value
    return out


def match_topics(path: str | os.PathLike[str], patterns: Iterable[str]) -> list[str]:
    """The log's topics matching any of ``patterns`` (exact names or globs like ``/fleet/*/status``)."""
    summary = read_summary(path)
    available = sorted({ch.topic for ch in summary.channels.values()})
    pats = list(patterns)
    chosen = [t for t in available if any(fnmatch.fnmatchcase(t, p) for p in pats)]
    if not chosen:
        raise LogReadError(f"no topic of {os.fspath(path)} matches {', '.join(pats)}; "
                           f"topics: {', '.join(available) or 'none'}")
    return chosen


def iter_rows(path: str | os.PathLike[str], patterns: Iterable[str]) -> Iterator[dict[str, Any]]:
    """Flattened rows of the matching topics, in log-time order."""
    for rec in iter_records(path, match_topics(path, patterns)):
        row = {"topic": rec.topic, "log_time_ns": rec.log_time_ns, "sequence": rec.sequence}
        for key, value in flatten(rec.decoded()).items():
            row[key if key not in _LEAD else f"message.{key}"] = value
        yield row


def export_topic(path: str | os.PathLike[str], patterns: Iterable[str], fmt: str, out: TextIO) -> int:
    """Write the matching topics to ``out`` as ``csv`` or ``json`` (JSON Lines); returns the row count.
    A damaged log is refused before anything is written (:mod:`~mission_io.mcaplog.verify`)."""
    if fmt not in FORMATS:
        raise LogReadError(f"export format {fmt!r} not understood: one of {', '.join(FORMATS)}")
    require_whole(path)
    rows = iter_rows(path, patterns)
    if fmt == "json":
        n = 0
        for row in rows:
            out.write(json.dumps(row, separators=(",", ":")) + "\n")
            n += 1
        return n
    table = list(rows)  # CSV needs every column before the first row
    columns: dict[str, None] = dict.fromkeys(_LEAD)
    for row in table:
        columns.update(dict.fromkeys(row))
    writer = csv.DictWriter(out, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in table:
        writer.writerow({k: _cell(v) for k, v in row.items()})
    return len(table)


def _cell(value: Any) -> Any:
    if isinstance(value, (list, dict)):
        return json.dumps(value, separators=(",", ":"))
    if value is None:
        return ""
    return value
