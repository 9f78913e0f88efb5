"""Reading a run log back: records in log-time order, topic choice, decoding, raw frames, the summary."""

from __future__ import annotations

import base64

import pytest

from mission_io.mcaplog import LogReadError, RunLog, iter_records, read_summary
from mission_io.mcaplog.reader import utc_text
from tests.mission_io.mcaplog.conftest import S, T0

FRAME = bytes([0xFD, 1, 0, 0, 7, 1, 1, 0, 0, 0, 0x42, 0xAA, 0xBB])


def test_records_come_in_log_time_order_with_their_bytes(small_log):
    records = list(iter_records(small_log))
    times = [r.log_time_ns for r in records]
    assert times == sorted(times) and times[0] == T0 and times[-1] == T0 + 2 * S
    status = next(r for r in records if r.topic == "/fleet/ugv2/status")
    assert status.schema_name == "mtusp.FleetStatus" and status.message_encoding == "json"
    assert status.decoded() == {"vehicle": "ugv2", "x_m": 0.0, "battery": {"pct": 90}, "mode": "AUTO"}
    assert status.data == b'{"vehicle":"ugv2","x_m":0.0,"battery":{"pct":90},"mode":"AUTO"}'


def test_topics_are_chosen_by_name(small_log):
    assert {r.topic for r in iter_records(small_log, ["/fleet/ugv1/status", "/events"])} == {"/fleet/ugv1/status",
                                                                                            "/events"}
    assert [r.topic for r in iter_records(small_log, ["/events"])] == ["/events"]
    assert list(iter_records(small_log, ["/nothing/here"])) == []


def test_a_raw_frame_reads_back_byte_for_byte_and_a_status_has_none(tmp_path):
    path = tmp_path / "frames.mcap"
    with RunLog(path) as log:
        log.mavlink("ugv1", "tx", FRAME, t_ns=T0)
        log.status("ugv1", {"x_m": 1.0}, t_ns=T0 + 1)
    frame, status = iter_records(path)
    assert frame.mavlink_bytes() == FRAME
    assert frame.decoded()["data"] == base64.b64encode(FRAME).decode()
    with pytest.raises(LogReadError, match="no raw frame"):
        status.mavlink_bytes()


def test_the_summary_counts_messages_and_channels(small_log):
    summary = read_summary(small_log)
    assert summary.statistics.message_count == 10
    assert len(summary.channels) == 5


def test_a_missing_file_or_one_that_is_not_mcap_is_one_clear_error(tmp_path):
    with pytest.raises(LogReadError, match="cannot open log"):
        list(iter_records(tmp_path / "missing.mcap"))
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"no mcap here")
    with pytest.raises(LogReadError):
        read_summary(junk)


def test_utc_text_names_the_instant():
    assert utc_text(T0) == "2023-11-14 22:13:20.000"
