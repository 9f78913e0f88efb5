"""Progress monitoring in a whole run (``launch.Survey``: rover processes, bridges, Zenoh) in
which one rover's wheels are stuck: it is noticed, recovery is tried, and it is given up. The
monitor's decisions alone: tests/fleet/test_progress.py."""

from __future__ import annotations

from fleet.events import RecoveryTried, StallCleared, VehicleStalled
from fleet.progress import NO_PROGRESS


def test_stuck_rover_in_a_mock_fleet_is_recovered_or_given_up_and_the_run_completes(tmp_path):
    import mtusp
    from fleet.coordinator import CoordinatorConfig
    from fleet.events import Finished, Replanned, VehicleLost
    from fleet.mock import MockFleet, RoverSpec
    from fleet.scenario import VehicleEntry
    from fleet.zconfig import ZenohSettings, loopback_endpoint
    from mission_io.geodesy import GeoFrame
    from mission_io.mcaplog import iter_records
    from mtusp.app.demo import depot_starts
    from mtusp.app.launch import Survey
    import json

    scale = 10.0
    frame = GeoFrame(47.397742, 8.545594, 488.0)
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    ids = ["ugv1", "ugv2", "ugv3"]
    specs = []
    for i, (x, y) in enumerate(depot_starts(area, 3)):
        lat, lon, alt = frame.to_wgs84(x, y)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, speed_m_s=2.0,
                               time_scale=scale, stuck_at_s=0.0 if ids[i] == "ugv2" else None,
                               upload_item_interval_ms=2.0))
    config = CoordinatorConfig(sensor_range_m=8.0, plan_seconds=1.0, replan_seconds=0.3, seed=1,
                               run_timeout_s=90.0, time_scale=scale, vehicle_model=mtusp.vehicle.VehicleModel(
                                   speed_m_s=2.0))
    with MockFleet.spawn(specs, transport="udp") as mocks:
        vehicles = [VehicleEntry(v, r.url, r.sysid) for v, r in zip(ids, mocks.rovers)]
        with Survey(area, frame, vehicles, config, tmp_path,
                    zenoh=ZenohSettings(listen=(loopback_endpoint(),))) as survey:
            result = survey.run()
            out = survey.write_outputs("stuck")
    events = survey.coordinator.bus.history
    assert result.outcome == "complete" and result.coverage == 1.0, result.message
    about = [e for e in events if getattr(e, "vehicle", None) == "ugv2" and isinstance(
        e, (VehicleStalled, RecoveryTried, StallCleared, VehicleLost))]
    assert [type(e) for e in about] == [VehicleStalled, RecoveryTried, VehicleLost], about
    stalled, tried, lost = about
    assert stalled.reason == NO_PROGRESS and stalled.version == 1
    assert tried.ok, tried.error                         # the bridge set the next item current
    assert lost.cause == "stalled" and "skip to waypoint" in lost.detail
    replans = [e for e in events if isinstance(e, Replanned)]
    assert replans and replans[0].lost == ("ugv2",) and set(replans[0].survivors) == {"ugv1", "ugv3"}
    assert events.index(lost) < events.index(replans[0]) < events.index(
        next(e for e in events if isinstance(e, Finished)))
    # the summary and the log name it
    assert [(l.vehicle, l.cause) for l in result.losses] == [("ugv2", "stalled")]
    assert any(line.startswith("stalled: ugv2") and "given up" in line for line in result.summary_lines())
    summary = json.loads(out.summary_json.read_text())
    assert summary["stalls"][0]["vehicle"] == "ugv2" and summary["stalls"][0]["outcome"] == "lost"
    logged = [json.loads(r.data) for r in iter_records(out.mcap) if r.topic == "/events"]
    kinds = [(e["kind"], e.get("vehicle")) for e in logged]
    assert ("stalled", "ugv2") in kinds and ("recovery", "ugv2") in kinds and ("lost", "ugv2") in kinds
    # every plan was made for the run's vehicle model
    assert all(p.plan.to_json()["vehicle"]["speed_m_s"] == 2.0 for p in result.plans)
