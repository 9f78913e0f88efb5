"""`log_info` on a small hand-checkable log: counts, duration, vehicles, plans, events."""

from __future__ import annotations

import pytest

from mission_io.mcaplog import LogReadError, log_info
from tests.mission_io.mcaplog.conftest import S, T0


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


def test_info_of_a_file_without_a_summary_is_refused_naming_recover(small_log, tmp_path):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(small_log.read_bytes()[:-100])
    with pytest.raises(LogReadError, match="mtusp log recover"):
        log_info(cut)
