"""Live separation end to end: mock rovers (subprocesses, MAVLink over UDP), a bridge process each,
real Zenoh over loopback, the coordinator in this process driving a given first plan whose routes
meet. Each run must end ``complete`` with no two bodies closer than the separation, measured from
the run's MCAP log alone (every status position, interpolated at 10 Hz)."""

from __future__ import annotations

import json
from contextlib import contextmanager

import numpy as np
import pytest

from fleet.coordinator import CoordinatorConfig
from fleet.events import DeadlockBroken, VehicleCollided, VehicleHeld, VehicleLost, VehicleReleased, VehicleStalled
from fleet.scenario import VehicleEntry
from fleet.zconfig import ZenohSettings, loopback_endpoint
from mission_io.geodesy import GeoFrame
from mtusp.document import Plan, PlanStats, VehiclePlan
from mtusp.area import Area
from mtusp.vehicle import VehicleModel

FRAME = GeoFrame(47.397742, 8.545594, 488.0)
SPEED, SCALE, RADIUS, SEPARATION = 1.0, 3.0, 0.3, 0.3
MODEL = VehicleModel(robot_radius_m=RADIUS, speed_m_s=SPEED)


def least_gap_from_log(path) -> tuple[float, tuple[str, str], object]:
    """The least gap between two rover bodies per the log's fixes alone (a dead rover standing where
    it stopped), and the whole report (mission_io.mcaplog.separation)."""
    from mission_io.mcaplog import measure_separation

    report = measure_separation(path, robot_radius_m=RADIUS, separation_m=SEPARATION)
    least = report.least
    return least.least_gap_m, (least.a, least.b), report


@contextmanager
def drive(tmp_path, area: Area, routes: dict[str, list], sensor_range_m: float, faults=None, **config):
    """The given ``routes`` (the first of each its start) as the first plan of a survey of ``area``;
    ``faults``: mock-rover faults per vehicle (RoverSpec fields). Yields the survey, the events seen
    and the mock rovers by vehicle id."""
    from fleet.mock import MockFleet, RoverSpec
    from mtusp.app.launch import Survey

    specs = []
    for i, (v, wps) in enumerate(routes.items()):
        lat, lon, alt = FRAME.to_wgs84(*wps[0])
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, speed_m_s=SPEED,
                               time_scale=SCALE, **(faults or {}).get(v, {})))
    with MockFleet.spawn(specs, transport="udp", contact=True) as mocks:   # bodies that touch collide
        vehicles = [VehicleEntry(v, r.url, r.sysid, "ardupilot") for v, r in zip(routes, mocks.rovers)]
        cfg = CoordinatorConfig(sensor_range_m=sensor_range_m, plan_seconds=1.0, replan_seconds=0.3, seed=1,
                                run_timeout_s=50.0, vehicle_model=MODEL, time_scale=SCALE, **config)
        survey = Survey(area, FRAME, vehicles, cfg, tmp_path, zenoh=ZenohSettings(listen=(loopback_endpoint(),),
                                                                                    lease_ms=1000))
        events: list = []
        survey.coordinator.bus.subscribe(events.append)
        survey.coordinator.first_plan = Plan(vehicles=tuple(VehiclePlan(id=v, waypoints=w) for v, w in routes.items()),
                                             sensor_range_m=sensor_range_m, alpha=1.0, vehicle=MODEL,
                                             stats=PlanStats(sets=0, elapsed_s=0.0, iterations=0, seed=1))
        try:
            survey.start_bridges()
            yield survey, events, dict(zip(routes, mocks.rovers))
        finally:
            survey.close()


def run_killing(survey, vehicle: str, when, kill) -> tuple:
    """``survey.run()``, calling ``kill()`` once on the first status of ``vehicle`` that ``when(status)``
    accepts; (the run's result, the wall time_ns of the kill or None)."""
    import threading
    import time

    from fleet import keys
    from fleet.records import VehicleStatus
    from fleet.zconfig import open_session

    killed, lock = [], threading.Lock()
    spy = open_session(ZenohSettings(connect=survey.zenoh.listen))

    def on_status(sample):
        st = VehicleStatus.from_json(sample.payload.to_bytes())
        with lock:
            if not killed and when(st):
                killed.append(time.time_ns())
                kill()
    sub = spy.declare_subscriber(keys.status(vehicle), on_status)
    try:
        return survey.run(), (killed[0] if killed else None)
    finally:
        sub.undeclare()
        spy.close()


def _of(events, kind, **match):
    return [e for e in events if isinstance(e, kind) and all(getattr(e, k) == v for k, v in match.items())]


def plus_area(south_m: int = 0) -> Area:
    """Two aisles 3 m wide crossing in the middle of a 25 m square (the north-south one from y =
    ``south_m``)."""
    free = np.zeros((25, 25), dtype=bool)
    free[11:14, :] = True
    free[:25 - south_m, 11:14] = True        # row 0 is the north edge
    return Area(free, resolution=1.0, name="plus")


def test_two_routes_crossing_at_an_intersection_one_waits_for_the_other(tmp_path):
    routes = {"ugv1": [(0.5, 12.5), (24.5, 12.5)], "ugv2": [(12.5, 0.5), (12.5, 24.5)]}   # the same length
    with drive(tmp_path, plus_area(), routes, sensor_range_m=3.0) as (survey, events, _):
        result = survey.run()
        out = survey.write_outputs("crossing")
    assert result.outcome == "complete", result.message
    held = _of(events, VehicleHeld)
    assert held and len({e.vehicle for e in held}) == 1, held          # one waits, the other drives on
    waiter = held[0].vehicle
    assert held[0].blocker == ({"ugv1", "ugv2"} - {waiter}).pop()
    assert all(e.ok and e.method == "mode" for e in held)
    assert _of(events, VehicleReleased, vehicle=waiter)
    assert not _of(events, VehicleStalled) and not _of(events, VehicleLost) and not _of(events, DeadlockBroken)
    gap, pair, report = least_gap_from_log(out.mcap)
    assert gap >= SEPARATION and report.kept, (gap, pair)
    assert not _of(events, VehicleCollided)
    sep = result.separation
    assert sep.holds >= 1 and sep.held_s > 0 and sep.least_gap_m >= SEPARATION
    print(f"crossing: least body gap {gap:.2f} m from the log ({sep.least_gap_m:.2f} m live), held {sep.held_s:.1f} s")


def aisle_area() -> Area:
    """Two 5 m rooms joined by an aisle one rover wide (1 m, 15 m long)."""
    free = np.zeros((5, 25), dtype=bool)
    free[:, :5] = True
    free[:, 20:] = True
    free[2, :] = True
    return Area(free, resolution=1.0, name="aisle")


def test_head_on_in_a_one_lane_aisle_is_broken_by_a_back_off(tmp_path):
    routes = {"ugv1": [(1.5, 1.5), (4.5, 2.5), (20.5, 2.5), (23.5, 4.5)],
              "ugv2": [(23.5, 0.5), (20.5, 2.5), (4.5, 2.5), (1.5, 4.5)]}
    with drive(tmp_path, aisle_area(), routes, sensor_range_m=3.0) as (survey, events, _):
        result = survey.run()
        out = survey.write_outputs("aisle")
    assert result.outcome == "complete", result.message
    broken = _of(events, DeadlockBroken)
    assert len(broken) == 1 and broken[0].action == "back_off" and broken[0].ok, broken
    assert set(broken[0].vehicles) == {"ugv1", "ugv2"} and broken[0].moved == "ugv1"    # the shorter route yields
    t_cycle = min(e.t_s for e in _of(events, VehicleHeld))
    assert broken[0].t_s - t_cycle < 10.0                       # detected and broken within seconds
    assert not _of(events, VehicleStalled) and not _of(events, VehicleLost)
    gap, pair, report = least_gap_from_log(out.mcap)
    assert gap >= SEPARATION and report.kept, (gap, pair)
    assert not _of(events, VehicleCollided)
    sep = result.separation
    assert sep.deadlocks == 1 and sep.least_gap_m >= SEPARATION
    print(f"aisle: least body gap {gap:.2f} m from the log ({sep.least_gap_m:.2f} m live), held {sep.held_s:.1f} s, "
          f"{sep.holds} holds")


def test_a_late_rover_slowed_by_a_fault_meets_a_punctual_one_and_one_waits(tmp_path):
    # As planned, ugv2 (4 m from the crossing) is past it long before ugv1 (12 m) comes; at 0.4 of
    # its speed it is there when ugv1 is
    routes = {"ugv1": [(0.5, 12.5), (24.5, 12.5)], "ugv2": [(12.5, 8.5), (12.5, 24.5)]}
    with drive(tmp_path, plus_area(south_m=6), routes, sensor_range_m=3.0,
               faults={"ugv2": {"speed_factor": 0.4}}) as (survey, events, _):
        result = survey.run()
        out = survey.write_outputs("late")
    assert result.outcome == "complete", result.message
    held = _of(events, VehicleHeld)
    assert held and all(e.ok for e in held), held
    assert {e.blocker for e in held} <= {"ugv1", "ugv2"} and len({e.vehicle for e in held}) == 1
    assert not _of(events, VehicleStalled) and not _of(events, VehicleLost) and not _of(events, DeadlockBroken)
    gap, pair, report = least_gap_from_log(out.mcap)
    assert gap >= SEPARATION and report.kept, (gap, pair)
    assert not _of(events, VehicleCollided)
    sep = result.separation
    print(f"late: least body gap {gap:.2f} m from the log ({sep.least_gap_m:.2f} m live), held {sep.held_s:.1f} s")


def test_survivors_replan_across_a_lost_rovers_area_and_keep_clear_of_where_it_stands(tmp_path):
    import signal

    area = Area(np.ones((6, 24), dtype=bool), resolution=1.0, name="hall")
    routes = {"ugv1": [(0.5, 1.5), (10.5, 1.5)], "ugv2": [(0.5, 4.5), (10.5, 4.5)],
              "ugv3": [(2.5, 3.0), (12.0, 3.0), (23.5, 3.0)]}      # ugv3 alone sees the far end
    with drive(tmp_path, area, routes, sensor_range_m=3.0) as (survey, events, mocks):
        def kill():
            survey.bridges["ugv3"].popen.send_signal(signal.SIGKILL)
            mocks["ugv3"].kill()
        result, killed_ns = run_killing(survey, "ugv3", lambda st: st.plan_version == 1 and st.waypoint_reached >= 1,
                                        kill)
        out = survey.write_outputs("lost")
    assert killed_ns is not None
    assert result.outcome == "complete", result.message
    assert [l.vehicle for l in result.losses] == ["ugv3"] and len(result.replans) == 1
    from mission_io.mcaplog import iter_records

    request = [json.loads(r.data) for r in iter_records(out.mcap) if r.topic == "/plan/request"][-1]
    assert len(request["blocked_m"]) == 1            # the lost rover, an obstacle of the replan
    dead = np.asarray(request["blocked_m"][0][:2])
    closest = {}
    for rec in iter_records(out.mcap):       # the survivors' reported positions after the kill
        if rec.topic.startswith("/fleet/") and rec.topic.endswith("/status"):
            st = json.loads(rec.data)
            if st["vehicle"] != "ugv3" and st["x_m"] is not None and st["time_ns"] > killed_ns:
                gap = float(np.hypot(st["x_m"] - dead[0], st["y_m"] - dead[1])) - 2 * RADIUS
                closest[st["vehicle"]] = min(closest.get(st["vehicle"], np.inf), gap)
    assert min(closest.values()) >= SEPARATION, closest
    gap, pair, report = least_gap_from_log(out.mcap)
    assert gap >= SEPARATION and report.kept, (gap, pair)
    assert not _of(events, VehicleCollided)
    sep = result.separation
    print(f"lost: survivors' least gap to the dead rover {min(closest.values()):.2f} m, least body gap {gap:.2f} m "
          f"({sep.least_gap_m:.2f} m live), held {sep.held_s:.1f} s")


def test_a_rover_whose_route_crosses_a_neighbours_at_once_starts_held_and_is_started_when_clear(tmp_path):
    area = Area(np.ones((6, 12), dtype=bool), resolution=1.0, name="bay")
    # parked 1.4 m apart; ugv2's route crosses ugv1's within a metre of their starts
    routes = {"ugv1": [(1.5, 2.5), (10.5, 2.5)], "ugv2": [(2.5, 1.5), (2.5, 5.5), (10.5, 5.5)]}
    with drive(tmp_path, area, routes, sensor_range_m=3.0) as (survey, events, _):
        result = survey.run()
        out = survey.write_outputs("bay")
    assert result.outcome == "complete", result.message
    first = _of(events, VehicleHeld)[0]
    assert first.method == "not_started" and first.vehicle == "ugv1" and first.blocker == "ugv2", first
    assert _of(events, VehicleReleased, vehicle="ugv1")
    assert not _of(events, VehicleStalled) and not _of(events, VehicleLost)
    gap, pair, report = least_gap_from_log(out.mcap)
    assert gap >= SEPARATION and report.kept, (gap, pair)
    assert not _of(events, VehicleCollided)
    print(f"start: least body gap {gap:.2f} m from the log, held {result.separation.held_s:.1f} s")


def test_a_rover_whose_autopilot_dies_ahead_on_the_route_of_another_is_never_run_into(tmp_path):
    """Its bridge goes on sending its last position (fresh statuses, a stale fix) until the heartbeat
    timeout declares it lost: meanwhile it stands where it was heard, or anywhere it could have
    driven since; the rover behind it (the lower priority, predicted to follow) is held out of
    that, then replanned around where it stopped."""
    area = Area(np.ones((6, 24), dtype=bool), resolution=1.0, name="hall")
    routes = {"ugv1": [(0.5, 2.5), (14.5, 2.5)],            # behind, the shorter route: it yields
              "ugv2": [(3.5, 2.5), (22.5, 2.5)]}             # ahead, on the same line
    with drive(tmp_path, area, routes, sensor_range_m=3.0) as (survey, events, mocks):
        result, killed_ns = run_killing(survey, "ugv2", lambda st: st.plan_version == 1 and (st.x_m or 0.0) >= 8.0,
                                        mocks["ugv2"].kill)          # the autopilot only: its bridge lives on
        out = survey.write_outputs("dead-ahead")
    assert killed_ns is not None
    assert [l.vehicle for l in result.losses] == ["ugv2"], result.losses
    gap, pair, report = least_gap_from_log(out.mcap)
    assert gap >= SEPARATION and report.kept, (gap, pair)
    assert not _of(events, VehicleCollided)
    assert result.outcome == "complete", result.message
    print(f"dead ahead: least body gap {gap:.2f} m from the log ({result.separation.least_gap_m:.2f} m live)")
