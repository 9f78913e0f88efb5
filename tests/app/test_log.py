"""`mtusp log info|export|separation|recover`: the summary, the exports, the verdict and the repair as printed;
bad input exit 2."""

from __future__ import annotations

import csv
import json
import re

import pytest
from mcap.reader import make_reader

from mission_io.mcaplog import LogReadError, RecoverError, iter_records, measure_separation, read_summary, recover
from mtusp.app import main
from tests.mission_io.mcaplog.conftest import small_log  # noqa: F401  (the fixture)
from tests.mission_io.mcaplog.test_recover import CHUNK, PAD, _kill_mid_run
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


def test_one_rover_or_none_is_nothing_to_compare(tmp_path, capsys):
    path = tmp_path / "run.mcap"
    _write(path, {"ugv1": CROSSING["ugv1"]})
    assert measure_separation(path).least is None and measure_separation(path).kept
    assert main(["log", "separation", str(path)]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("verdict: nothing to compare")
    with pytest.raises(LogReadError):
        measure_separation(tmp_path / "missing.mcap")


def test_sigkilled_writer_recovers_all_but_the_last_chunk(tmp_path):
    broken, fixed = tmp_path / "broken.mcap", tmp_path / "fixed.mcap"
    logged = _kill_mid_run(broken, at_least=1500)
    with open(broken, "rb") as f, pytest.raises(Exception):
        list(make_reader(f).iter_messages())  # the plain reader cannot open it
    assert main(["log", "recover", str(broken), str(fixed)]) == 0
    seq = [r.decoded()["i"] for r in iter_records(fixed, ["/fleet/ugv1/status"])]
    assert seq == list(range(len(seq)))  # a prefix, in order, nothing garbled
    msg_bytes = len(json.dumps({"i": logged, "pad": PAD}, separators=(",", ":"))) + 40
    per_chunk = -(-CHUNK // msg_bytes) + 1  # the writer closes a chunk once it holds CHUNK bytes
    assert logged - per_chunk <= len(seq) <= logged
    assert [r.decoded()["reason"] for r in iter_records(fixed, ["/plan"])] == ["initial"]
    summary = read_summary(fixed)
    assert summary.statistics.message_count == len(seq) + 1
    assert summary.statistics.chunk_count >= 10


def test_recover_refuses_what_is_not_mcap(tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(RecoverError, match="not an MCAP file"):
        recover(junk, tmp_path / "out.mcap")
    assert main(["log", "recover", str(junk), str(tmp_path / "out.mcap")]) == 2
    assert "mtusp log: error:" in capsys.readouterr().err


def test_log_grid_writes_the_seen_cells_at_a_time_as_a_png(tmp_path, capsys):
    from PIL import Image

    from tests.mission_io.mcaplog.test_gridimage import seen_log

    path, out = tmp_path / "run.mcap", tmp_path / "seen.png"
    seen_log(path)
    assert main(["log", "grid", str(path), "--at", "2.5", "--png", str(out), "--scale", "2"]) == 0
    assert "/seen at +2.000 s, 7 x 5 cells (value: cells 0: 1, 1: 30, 2: 4)" in capsys.readouterr().out
    assert Image.open(out).size == (14, 10)
    assert main(["log", "grid", str(path), "--at", "-1", "--png", str(out)]) == 2
    assert "--at -1" in capsys.readouterr().err
