"""The run recorder writes what the coordinator sees and decides into a real MCAP log."""

import numpy as np

import mtusp
from fleet import reproduce
from fleet.events import PlanMade, VehicleLost
from fleet.recorder import RunRecorder
from fleet.records import VehicleStatus
from fleet.replan import PlanRequest, make_plan
from mtusp.params import PlanParams
from mission_io.geodesy import GeoFrame
from mission_io.mcaplog import RunLog, iter_records, topics


def _area():
    free = np.ones((8, 10), dtype=bool)
    free[2:6, 4] = False
    return mtusp.from_array(free, name="wall")


def test_statuses_fixes_mavlink_plans_with_their_inputs_and_events(tmp_path):
    area = _area()
    outcome = make_plan(area, PlanRequest(vehicle_ids=("a",), starts_m=((0.5, 0.5),),
                                          params=PlanParams(sensor_range_m=3.0, alpha=1.0, time_limit_s=0.3, seed=1)))
    path = tmp_path / "run.mcap"
    lost = VehicleLost(vehicle="a", cause="silence", detail="no status for 1.60 s", t_s=3.2, time_ns=5)
    with RunLog(path) as log:
        rec = RunRecorder(log, area, GeoFrame(47.0, 8.0, 400.0))
        rec.status(VehicleStatus("a", 1, 10, latitude_deg=47.0, longitude_deg=8.0, x_m=0.5, y_m=0.5))
        rec.status(VehicleStatus("a", 1, 11))  # no fix without a position
        rec.mavlink("a", "tx", b"\xfd\x01", 12)
        rec.plan(version=1, reason="initial", plan=outcome.plan, outcome=outcome)
        rec.plan(version=2, reason="topup", plan=outcome.plan, outcome=outcome)
        rec.event(lost)
    counts = {}
    for r in iter_records(path):
        counts[r.topic] = counts.get(r.topic, 0) + 1
    assert counts == {topics.status("a"): 2, topics.fix("a"): 1, topics.mavlink("a"): 1, topics.MAP: 1,
                      topics.COVER: 1, topics.MAP_GRID: 1, topics.PLAN_REQUEST: 2, topics.PLAN: 2,
                      topics.PLAN_GEOJSON: 2, topics.EVENTS: 1,
                      # the live layers (fleet.layerfeed): the map grid, a rover body, pose and transform, the
                      # routes of each plan, the event as a log line
                      topics.MAP_OCCUPANCY: 1, topics.SCENE_ROVERS: 1, topics.pose("a"): 1, topics.TF: 1,
                      topics.SCENE_ROUTES: 2, topics.LOG: 1}
    (ev,) = [r.decoded() for r in iter_records(path, [topics.EVENTS])]
    assert ev["kind"] == "lost" and ev["vehicle"] == "a" and ev["detail"] == "no status for 1.60 s"
    req = [r.decoded() for r in iter_records(path, [topics.PLAN_REQUEST])]
    assert [q["version"] for q in req] == [1, 2] and req[0]["starts_m"] == [[0.5, 0.5]]
    assert req[0]["iterations"] == outcome.iterations and req[0]["warm_start_version"] is None
    (grid,) = [r.decoded() for r in iter_records(path, [topics.MAP_GRID])]
    assert (reproduce.area_from_record(grid).free == area.free).all()


def test_a_plan_that_cannot_be_logged_does_not_stop_the_run(tmp_path, caplog):
    area = _area()
    outcome = make_plan(area, PlanRequest(vehicle_ids=("a",), starts_m=((0.5, 0.5),),
                                          params=PlanParams(sensor_range_m=3.0, alpha=1.0, time_limit_s=0.3, seed=1)))
    with RunLog(tmp_path / "run.mcap") as log:
        rec = RunRecorder(log, area)
        rec.plan(version=-1, reason="initial", plan=outcome.plan, outcome=outcome)  # bad version
        rec.event(PlanMade(version=1, reason="initial", vehicles=("a",), plan_s=0.3))
    assert "cannot log plan v-1" in caplog.text


def test_a_given_plan_with_no_cover_logs_the_map_alone_and_the_plan(tmp_path):
    from fleet.replan import given_plan

    area = _area()
    request = PlanRequest(vehicle_ids=("a",), starts_m=((0.5, 0.5),),
                          params=PlanParams(sensor_range_m=3.0, alpha=1.0, time_limit_s=0.3, seed=1))
    outcome = given_plan(make_plan(area, request).plan, request)
    assert outcome.cover is None
    path = tmp_path / "run.mcap"
    with RunLog(path) as log:
        RunRecorder(log, area, GeoFrame(47.0, 8.0, 400.0)).plan(version=1, reason="initial", plan=outcome.plan,
                                                                 outcome=outcome)
    topics_seen = {r.topic for r in iter_records(path)}
    assert topics.MAP in topics_seen and topics.PLAN in topics_seen and topics.COVER not in topics_seen
