"""A link loss is not a death (issue 12), in whole runs (``launch.Survey``: mock rovers, a bridge
process each, real Zenoh over loopback): a rover whose MAVLink link drops for 3 s is declared
lost, its work replanned; when it is heard again it is re-admitted from where it stands and
given a share of what is still unseen. The re-admission rule alone: tests/fleet/test_readmit.py."""

from __future__ import annotations

import threading
import time

import mtusp
from fleet.coordinator import CoordinatorConfig
from fleet.events import AssignmentHeld, Replanned, VehicleLost, VehicleReadmitted
from fleet.scenario import VehicleEntry
from fleet.zconfig import ZenohSettings, loopback_endpoint
from mission_io.geodesy import GeoFrame
from mtusp.app.demo import depot_starts
from mtusp.app.launch import Survey
from mtusp.vehicle import VehicleModel

FRAME = GeoFrame(47.397742, 8.545594, 488.0)


def test_a_mock_link_cut_for_3_s_is_lost_by_heartbeat_then_readmitted_with_work(tmp_path):
    from fleet.mock import MockFleet, RoverSpec

    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    scale, speed = 8.0, 2.0
    ids = ["ugv1", "ugv2", "ugv3"]
    specs = []
    for i, (x, y) in enumerate(depot_starts(area, 3)):
        lat, lon, alt = FRAME.to_wgs84(x, y)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, speed_m_s=speed,
                               time_scale=scale))
    config = CoordinatorConfig(sensor_range_m=8.0, plan_seconds=1.0, replan_seconds=0.3, seed=1, status_timeout_s=1.5,
                               run_timeout_s=90.0, time_scale=scale, vehicle_model=VehicleModel(speed_m_s=speed))
    events: list = []
    cut: dict = {}
    with MockFleet.spawn(specs, transport="udp") as mocks:
        rovers = dict(zip(ids, mocks.rovers))
        vehicles = [VehicleEntry(v, r.url, r.sysid) for v, r in rovers.items()]
        with Survey(area, FRAME, vehicles, config, tmp_path, zenoh=ZenohSettings(listen=(loopback_endpoint(),)),
                    mcap=False) as survey:
            def outage():
                time.sleep(1.5)
                cut["t0"] = time.monotonic()
                rovers["ugv2"].drop()          # the radio goes: nothing out, nothing in
                time.sleep(3.0)
                rovers["ugv2"].undrop()
                cut["t1"] = time.monotonic()

            def on_event(ev):
                events.append(ev)
                if isinstance(ev, AssignmentHeld) and ev.vehicle == "ugv2" and ev.version == 1 and "thread" not in cut:
                    cut["thread"] = threading.Thread(target=outage, daemon=True)
                    cut["thread"].start()
            survey.coordinator.bus.subscribe(on_event)
            survey.start_bridges()
            result = survey.run()
            survey.write_outputs("readmit")
            cut["thread"].join(timeout=10)
    assert "t1" in cut, "the link was not restored during the run"
    assert result.outcome == "complete", result.message
    # the autopilot went silent while its bridge lived: observed first as the bridge's heartbeat report
    assert [(l.vehicle, l.cause) for l in result.losses] == [("ugv2", "heartbeat")]
    lost = next(e for e in events if isinstance(e, VehicleLost))
    (back,) = [e for e in events if isinstance(e, VehicleReadmitted)]
    assert back.vehicle == "ugv2" and back.lost_cause == "heartbeat" and back.away_s > 1.0
    assert events.index(lost) < events.index(back)
    replans = [e for e in events if isinstance(e, Replanned)]
    assert [r.reason for r in replans][:2] == ["dropout", "readmit"], replans
    dropout, readmit = replans[0], replans[1]
    assert "ugv2" not in dropout.survivors and dropout.held == ("ugv1", "ugv3")
    assert readmit.readmitted == ("ugv2",) and "ugv2" in readmit.held and readmit.failed == ()
    # the re-admitted rover holds its share (its bridge uploaded, verified and started it)
    assert any(isinstance(e, AssignmentHeld) and e.vehicle == "ugv2" and e.version == readmit.version for e in events)
    (rec,) = result.readmissions
    assert rec.version == readmit.version
    lines = result.summary_lines()
    assert any(line.startswith("re-admitted: ugv2 (lost by heartbeat)") for line in lines), lines
    js = result.to_json()
    assert js["readmissions"][0]["vehicle"] == "ugv2" and js["replans"][1]["readmitted"] == ["ugv2"]
    print(f"lost {lost.t_s:.2f} s into the run, re-admitted {back.away_s:.2f} s later, plan v{readmit.version}")


def test_a_replan_nobody_holds_is_reported_as_failed_not_as_held(tmp_path):
    """The survivor's bridge hangs while plan v2 is sent to it: it is lost during the assignment.
    The replan must say that nobody holds v2 (it printed "survivors ... hold new missions")."""
    import signal

    from fleet.events import AssignmentSent
    from mtusp.app.eventlines import replanned_line

    from fleet.mock import MockFleet, RoverSpec

    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    specs = []
    for i, (x, y) in enumerate(depot_starts(area, 2)):
        lat, lon, alt = FRAME.to_wgs84(x, y)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, speed_m_s=2.0,
                               time_scale=8.0))
    config = CoordinatorConfig(sensor_range_m=8.0, plan_seconds=1.0, replan_seconds=0.3, seed=1, assign_timeout_s=3.0,
                               run_timeout_s=60.0, time_scale=8.0, vehicle_model=VehicleModel(speed_m_s=2.0))
    events: list = []
    with MockFleet.spawn(specs, transport="udp") as mocks:
        rovers = dict(zip(["ugv1", "ugv2"], mocks.rovers))
        vehicles = [VehicleEntry(v, r.url, r.sysid) for v, r in rovers.items()]
        with Survey(area, FRAME, vehicles, config, tmp_path, zenoh=ZenohSettings(listen=(loopback_endpoint(),)),
                    mcap=False) as survey:
            def on_event(ev):
                events.append(ev)
                if isinstance(ev, AssignmentHeld) and ev.vehicle == "ugv1" and ev.version == 1:
                    t = threading.Timer(0.5, lambda: (rovers["ugv1"].kill(), survey.bridges["ugv1"].kill()))
                    t.daemon = True
                    t.start()
                if isinstance(ev, AssignmentSent) and ev.vehicle == "ugv2" and ev.version == 2 and ev.attempt == 1:
                    survey.bridges["ugv2"].popen.send_signal(signal.SIGSTOP)  # it never answers
            survey.coordinator.bus.subscribe(on_event)
            survey.start_bridges()
            try:
                result = survey.run()
            finally:
                survey.bridges["ugv2"].resume()
    (rp,) = [e for e in events if isinstance(e, Replanned)]
    assert rp.survivors == ("ugv2",) and rp.held == () and rp.failed == ("ugv2",)
    line = replanned_line(rp)
    assert "FAILED" in line and "hold new missions" not in line, line
    (rec,) = result.replans
    assert rec.holders == () and "FAILED" in rec.line()
    assert result.to_json()["replans"][0]["failed"] == ["ugv2"] and result.to_json()["replans"][0]["held"] == []
    assert result.outcome == "no_vehicle_left"
