"""Reading a run's MCAP log back for ``mtusp run --resume`` (fleet.resume): real MCAP files written
by the project's RunLog and RunRecorder, whole, cut short as a SIGKILL leaves them, and bad ones."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import mtusp
from fleet.errors import ResumeError
from fleet.events import AssignmentHeld, LinkChanged, OperatorCommanded, VehicleLost
from fleet.records import Assignment, VehicleStatus
from fleet.recorder import RunRecorder
from fleet.resume import read_resume_point
from mission_io.mcaplog import RunLog


@pytest.fixture(scope="module")
def area():
    return mtusp.read_map(mtusp.bundled_map("empty-32-32"))


def _plan(version):
    doc = Assignment.of_route("ugv1", version, [(0.5, 0.5), (10.5, 0.5), (10.5, 10.5)], sensor_range_m=8.0).document
    routes = list(doc.vehicles) + list(Assignment.of_route("ugv2", version, [(3.5, 0.5), (3.5, 20.5)]).document.vehicles)
    from dataclasses import replace

    return replace(doc, vehicles=tuple(routes))


def _write_log(path, area, *, close=True, statuses=40):
    """A run log as the coordinator writes it: map grid, plans v1 and v2, statuses, events."""
    runlog = RunLog(path, flush_interval_s=0.0)
    rec = RunRecorder(runlog, area)
    rec.map_and_grid()
    rec.event(LinkChanged(online=True, mode="peer", listening=("tcp/127.0.0.1:39999",)))
    rec.plan_only(version=1, reason="initial", plan=_plan(1))
    for k in range(statuses):
        for v, (x, y) in (("ugv1", (0.5 + 0.25 * k, 0.5)), ("ugv2", (3.5, 0.5 + 0.25 * k))):
            rec.status(VehicleStatus(vehicle=v, sysid=1, time_ns=k, x_m=x, y_m=y, plan_version=1,
                                     waypoint_reached=0 if k < 20 else 1, mode="AUTO"))
    rec.event(AssignmentHeld(vehicle="ugv1", version=1, items=3, upload_ms=10.0))
    rec.event(OperatorCommanded(action="pause", vehicles=("ugv1", "ugv2"), ok=True, message="paused"))
    rec.event(OperatorCommanded(action="resume", vehicles=("ugv2",), ok=True, message="resumed"))
    rec.event(OperatorCommanded(action="resume", vehicles=("ugv1",), ok=False, message="not done"))
    rec.event(VehicleLost(vehicle="ugv2", cause="liveliness", detail="token gone", t_s=1.0))
    rec.plan_only(version=2, reason="dropout", plan=_plan(2))
    if close:
        runlog.close()
    return runlog


def test_a_whole_log_gives_its_plans_tracks_losses_and_endpoint(area, tmp_path):
    _write_log(tmp_path / "run.mcap", area)
    p = read_resume_point(tmp_path / "run.mcap", area)
    assert [lp.version for lp in p.plans] == [1, 2] and p.latest.reason == "dropout"
    assert p.latest.plan.vehicle_ids == ("ugv1", "ugv2")
    assert len(p.tracks_m["ugv1"]) == 40 and p.tracks_m["ugv2"][-1] == (3.5, 0.5 + 0.25 * 39)
    assert (10.5, 0.5) in p.reached_m          # ugv1 reported reaching waypoint 1 of plan v1
    assert p.lost == ("ugv2",) and p.listening == ("tcp/127.0.0.1:39999",)
    assert p.paused == ("ugv1",)               # paused, and the resume that was refused left it so
    assert p.recovered == "" and p.finished == ""
    assert p.first_starts_m == ((0.5, 0.5), (3.5, 0.5))


def test_the_last_seen_grid_the_coordinator_logged_is_taken_too(area, tmp_path):
    from mission_io.mcaplog.layers import seen_layer

    runlog = _write_log(tmp_path / "run.mcap", area, close=False)
    for k in (1, 2):   # the coordinator's /seen layer, a second apart: the last one counts
        seen = np.zeros(area.free.shape, dtype=bool)
        seen[0, : 5 * k] = True                  # the northern row, west end
        runlog.layer(seen_layer(seen, area.free, area.resolution, area.origin, k))
    runlog.close()
    p = read_resume_point(tmp_path / "run.mcap", area)
    assert p.seen.shape == area.free.shape and int(p.seen.sum()) == 10 and p.seen[0, :10].all()
    _write_log(tmp_path / "old.mcap", area)      # a log without the layer
    assert read_resume_point(tmp_path / "old.mcap", area).seen is None


def test_a_log_cut_short_by_a_sigkill_is_read_as_far_as_it_is_whole(area, tmp_path):
    runlog = _write_log(tmp_path / "live.mcap", area, close=False)   # no summary, no footer: as killed
    shutil.copy(tmp_path / "live.mcap", tmp_path / "killed.mcap")
    runlog.close()
    size = (tmp_path / "killed.mcap").stat().st_size
    with open(tmp_path / "killed.mcap", "r+b") as f:                    # and its last chunk torn
        f.truncate(size - 20)
    p = read_resume_point(tmp_path / "killed.mcap", area)
    assert "cut short" in p.recovered and "bytes after the last whole chunk dropped" in p.recovered
    assert p.plans[0].version == 1 and len(p.tracks_m["ugv1"]) >= 30


def test_a_file_that_is_not_an_mcap_log_is_one_clear_error(area, tmp_path):
    bad = tmp_path / "notes.mcap"
    bad.write_text("not a log\n")
    with pytest.raises(ResumeError, match=r"notes\.mcap: not an MCAP run log \(no MCAP magic"):
        read_resume_point(bad, area)
    with pytest.raises(ResumeError, match="cannot open it"):
        read_resume_point(tmp_path / "missing.mcap", area)


def test_a_log_of_another_map_is_refused_naming_both(area, tmp_path):
    _write_log(tmp_path / "run.mcap", area)
    other = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    with pytest.raises(ResumeError, match=r"another map \(empty-32-32.*than the scenario's \(random-32-32-10"):
        read_resume_point(tmp_path / "run.mcap", other)


def test_a_log_without_a_plan_has_nothing_to_take_back(area, tmp_path):
    with RunLog(tmp_path / "run.mcap") as runlog:
        RunRecorder(runlog, area).map_and_grid()
    with pytest.raises(ResumeError, match="holds no plan"):
        read_resume_point(tmp_path / "run.mcap", area)


def test_the_map_grid_compared_is_the_free_space_not_only_the_name(area, tmp_path):
    _write_log(tmp_path / "run.mcap", area)
    free = area.free.copy()
    free[5, 5] = not free[5, 5]
    changed = mtusp.Area(free, area.resolution, area.origin, name=area.name)
    assert not np.array_equal(changed.free, area.free)
    with pytest.raises(ResumeError, match="another map"):
        read_resume_point(tmp_path / "run.mcap", changed)
