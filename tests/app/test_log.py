"""`mtusp log info|export|separation`: the summary, the exports and the verdict as printed; bad input exit 2."""

from __future__ import annotations

import csv
import json
import re

import pytest

from mtusp.app import main
from tests.mission_io.mcaplog.conftest import small_log  # noqa: F401  (the fixture)
from tests.mission_io.mcaplog.test_separation import CROSSING, _write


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


def test_export_unknown_topic_is_exit_2(small_log):
    assert main(["log", "export", str(small_log), "--topic", "/nope"]) == 2


def test_info_on_a_killed_runs_file_points_to_recover(small_log, tmp_path, capsys):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(small_log.read_bytes()[:-100])
    assert main(["log", "info", str(cut)]) == 2
    assert "mtusp log recover" in capsys.readouterr().err


def test_cli_prints_pairs_and_a_verdict_and_json(tmp_path, capsys):
    path = tmp_path / "run.mcap"
    _write(path, CROSSING)
    assert main(["log", "separation", str(path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "ugv1-ugv2: least centre distance 1.00 m at +5.0 s (body gap 0.40 m)" in out[1]
    assert out[-2] == "least body gap: 0.20 m (ugv1-ugv3 at +5.0 s)"
    assert out[-1].startswith("verdict: SEPARATION NOT KEPT: 1 pair closer than 0.30 m, least body gap 0.20 m")
    assert main(["log", "separation", str(path), "--robot-radius", "0.2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["kept"] and report["least_gap_m"] == pytest.approx(0.4) and report["least_pair"] == ["ugv1", "ugv3"]
    assert main(["log", "separation", str(path), "--robot-radius", "-1"]) == 2
    assert "robot_radius_m=-1.0 not understood" in capsys.readouterr().err
