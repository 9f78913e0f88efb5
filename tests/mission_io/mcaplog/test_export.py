"""`export_topic` and `flatten`: topics as CSV or JSON Lines with flattened fields."""

from __future__ import annotations

import csv
import io
import json

import pytest

from mission_io.mcaplog import LogReadError, export_topic, flatten
from mission_io.mcaplog.export import match_topics


def test_export_csv_to_a_stream_has_a_column_per_flattened_field(small_log):
    out = io.StringIO()
    export_topic(small_log, ["/fleet/ugv2/status"], "csv", out)
    rows = list(csv.DictReader(io.StringIO(out.getvalue())))
    assert [r["x_m"] for r in rows] == ["0.0", "1.0", "2.0"] and rows[2]["battery.pct"] == "88"
    assert {r["topic"] for r in rows} == {"/fleet/ugv2/status"}


def test_export_json_lines_of_two_topics_in_log_time_order(small_log):
    out = io.StringIO()
    export_topic(small_log, ["/events", "/fleet/ugv1/fix"], "json", out)
    rows = [json.loads(line) for line in out.getvalue().splitlines()]
    assert [r["topic"] for r in rows] == ["/fleet/ugv1/fix", "/events"]
    assert rows[1]["kind"] == "dropout" and rows[1]["vehicle"] == "ugv2"


def test_globs_choose_the_topics_the_log_holds(small_log):
    assert match_topics(small_log, ["/fleet/*/status"]) == ["/fleet/ugv1/status", "/fleet/ugv2/status"]
    assert match_topics(small_log, ["/plan", "/fleet/ugv1/*"]) == ["/fleet/ugv1/fix", "/fleet/ugv1/status", "/plan"]


def test_export_unknown_topic_names_the_topics_there_are(small_log):
    with pytest.raises(LogReadError, match="no topic .* matches /nope; topics: /events"):
        export_topic(small_log, ["/nope"], "csv", io.StringIO())


def test_flatten():
    assert flatten({"a": {"b": 1, "c": {"d": None}}, "e": [1, {"f": 2}], "g": {}}) == {
        "a.b": 1, "a.c.d": None, "e": [1, {"f": 2}], "g": {}}
    assert flatten(3) == {"value": 3}
