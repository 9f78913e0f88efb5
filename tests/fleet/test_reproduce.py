"""Planning inputs round-trip through their log records, and a changed input is noticed."""

import pytest

import mtusp
from fleet.reproduce import area_from_record, grid_record, reproduce
from mission_io.mcaplog import RunLog


def test_grid_record_round_trips():
    area = mtusp.random_area((13, 29), 0.3, seed=3, resolution=0.5)
    back = area_from_record(grid_record(area))
    assert (back.free == area.free).all() and back.resolution == 0.5 and back.origin == area.origin


def test_a_log_without_planning_inputs_is_refused(tmp_path):
    path = tmp_path / "plain.mcap"
    with RunLog(path) as log:
        log.event("hello")
    with pytest.raises(LookupError, match="no planning inputs"):
        reproduce(path)


def test_a_tampered_request_is_reported_different(tmp_path):
    from fleet import reproduce as rp
    from fleet.replan import PlanRequest, make_plan
    from mtusp.params import PlanParams

    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    req = PlanRequest(vehicle_ids=("ugv1", "ugv2"), starts_m=((0.5, 0.5), (31.5, 31.5)),
                      params=PlanParams(sensor_range_m=8.0, alpha=1.0, time_limit_s=0.5, seed=7))
    out = make_plan(area, req)
    path = tmp_path / "run.mcap"
    with RunLog(path) as log:
        log.grid(rp.grid_record(area))
        rec = rp.request_record(version=1, reason="initial", outcome=out)
        log.plan_request(rec)
        log.plan(out.plan.to_json(), 1, "initial")
        rec2 = dict(rec, version=2, starts_m=[[0.5, 0.5], [30.5, 31.5]])  # ugv2 one cell west
        log.plan_request(rec2)
        log.plan(out.plan.to_json(), 2, "tampered")
    first, second = reproduce(path)
    assert first.identical
    assert not second.identical and second.difference


def test_a_log_written_before_a_change_still_plans_again_identically():
    """tests/data/runlog-v1.mcap (tests/data/make_runlog_v1.py): its inputs still read and re-plan."""
    from pathlib import Path

    (first,) = reproduce(Path(__file__).parents[1] / "data" / "runlog-v1.mcap")
    assert first.version == 1 and first.reason == "initial"
    assert first.identical, first.difference
    assert first.replanned_makespan == first.logged_makespan


def test_every_planning_knob_is_logged_or_says_where_a_replan_takes_it_from():
    """A knob added to PlanParams fails here until /plan/request logs it (LOGGED_KNOBS, and the schema
    names its key) or NOT_LOGGED says where a replan takes it from."""
    import dataclasses

    from fleet.reproduce import _OPTIONAL, LOGGED_KNOBS, NOT_LOGGED, logged_knobs
    from mission_io.mcaplog.schemas import PLAN_REQUEST
    from mtusp.params import PlanParams

    fields = [f.name for f in dataclasses.fields(PlanParams)]
    logged = [knob.field for knob in LOGGED_KNOBS]
    assert sorted(logged + list(NOT_LOGGED)) == sorted(fields) and not set(logged) & set(NOT_LOGGED)
    keys = {knob.key for knob in LOGGED_KNOBS}
    assert keys <= set(PLAN_REQUEST["properties"])
    read = {knob.key for knob in LOGGED_KNOBS if knob.read is not None}  # a replan needs these, or their default
    assert read & set(PLAN_REQUEST["required"]) == read - set(_OPTIONAL)
    knobs = logged_knobs({"alpha": 0.5, "seed": 3, "seconds": 2.0})  # range and finish absent: their meaning
    assert knobs == {"sensor_range_m": float("inf"), "alpha": 0.5, "finish": "free", "seed": 3}
    with pytest.raises(KeyError):
        logged_knobs({"seed": 3})
