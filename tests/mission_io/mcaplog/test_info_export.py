"""`mtusp log info` and `mtusp log export` on a small hand-checkable log."""

from __future__ import annotations

import csv
import io
import json
import re

import pytest

from mission_io.mcaplog import LogReadError, RunLog, export_topic, flatten, log_info
from mtusp.app import main

T0 = 1_700_000_000_000_000_000
S = 1_000_000_000


@pytest.fixture
def small_log(tmp_path):
    """Two rovers, 3 statuses each over 2 s, one dropout, two plans."""
    path = tmp_path / "small.mcap"
    plan = {"vehicles": [{"id": "ugv1", "waypoints": [[0, 0], [12.25, 0]], "surveillance": [1]},
                         {"id": "ugv2", "waypoints": [[0, 1], [7.75, 1]], "surveillance": [1]}],
            "sensor_range": 2.0, "alpha": 1.0, "objective": {"makespan": 12.25, "total": 20.0}}
    with RunLog(path) as log:
        log.plan(plan, 0, "initial", t_ns=T0)
        for k in range(3):
            for v in ("ugv1", "ugv2"):
                log.status(v, {"vehicle": v, "x_m": float(k), "battery": {"pct": 90 - k}, "mode": "AUTO"},
                           t_ns=T0 + k * S)
        log.fix("ugv1", 59.5, 18.25, 3.0, t_ns=T0 + S)
        log.event("dropout", t_ns=T0 + 2 * S, vehicle="ugv2")
        plan2 = {**plan, "vehicles": plan["vehicles"][:1], "objective": {"makespan": 12.25, "total": 12.25}}
        log.plan(plan2, 1, "replan after ugv2 lost", t_ns=T0 + 2 * S)
    return path


def test_log_info_counts_and_lists_plans_and_events(small_log):
    info = log_info(small_log)
    assert info.message_count == 2 + 6 + 1 + 1
    assert info.duration_s == pytest.approx(2.0)
    assert info.vehicles == ("ugv1", "ugv2")
    counts = {t.topic: t.message_count for t in info.topics}
    assert counts == {"/plan": 2, "/fleet/ugv1/status": 3, "/fleet/ugv2/status": 3, "/fleet/ugv1/fix": 1,
                      "/events": 1}
    assert [(p.version, p.reason, p.vehicles) for p in info.plans] == [
        (0, "initial", ("ugv1", "ugv2")), (1, "replan after ugv2 lost", ("ugv1",))]
    assert info.plans[0].makespan == 12.25
    assert [(e.kind, e.fields, e.log_time_ns) for e in info.events] == [("dropout", {"vehicle": "ugv2"}, T0 + 2 * S)]


def test_cli_info_prints_the_summary(small_log, capsys):
    assert main(["log", "info", str(small_log)]) == 0
    out = capsys.readouterr().out
    assert "(2.000 s)" in out and "vehicles  ugv1, ugv2" in out
    assert re.search(r"/fleet/ugv2/status +3  mtusp.FleetStatus", out)
    assert "v1  +   2.000 s  replan after ugv2 lost  [ugv1]" in out
    assert "dropout  vehicle=ugv2" in out


def test_export_csv_flattens_fields_into_columns(small_log, tmp_path):
    out = tmp_path / "status.csv"
    assert main(["log", "export", str(small_log), "--topic", "/fleet/*/status", "--format", "csv",
                 "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0]) == ["topic", "log_time_ns", "sequence", "vehicle", "x_m", "battery.pct", "mode"]
    assert len(rows) == 6
    assert [(r["vehicle"], r["x_m"], r["battery.pct"]) for r in rows[:2]] == [("ugv1", "0.0", "90"),
                                                                             ("ugv2", "0.0", "90")]
    assert [int(r["log_time_ns"]) for r in rows] == sorted(int(r["log_time_ns"]) for r in rows)


def test_export_json_lines_keeps_types(small_log, capsys):
    assert main(["log", "export", str(small_log), "--topic", "/fleet/ugv1/fix", "--format", "json"]) == 0
    (line,) = capsys.readouterr().out.splitlines()
    row = json.loads(line)
    assert row["latitude"] == 59.5 and row["timestamp.sec"] == 1_700_000_001 and row["timestamp.nsec"] == 0
    assert row["position_covariance"] == [0.0] * 9


def test_export_unknown_topic_names_the_topics_there_are(small_log):
    with pytest.raises(LogReadError, match="no topic .* matches /nope; topics: /events"):
        export_topic(small_log, ["/nope"], "csv", io.StringIO())
    assert main(["log", "export", str(small_log), "--topic", "/nope"]) == 2


def test_info_on_a_killed_runs_file_points_to_recover(small_log, tmp_path, capsys):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(small_log.read_bytes()[:-100])
    assert main(["log", "info", str(cut)]) == 2
    assert "mtusp log recover" in capsys.readouterr().err


def test_flatten():
    assert flatten({"a": {"b": 1, "c": {"d": None}}, "e": [1, {"f": 2}], "g": {}}) == {
        "a.b": 1, "a.c.d": None, "e": [1, {"f": 2}], "g": {}}
    assert flatten(3) == {"value": 3}
