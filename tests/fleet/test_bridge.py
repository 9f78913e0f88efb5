"""One bridge process between one mock rover and a Zenoh session of the test."""

import dataclasses
import math
import threading
import time
from contextlib import contextmanager

import pytest

from fleet import keys
from fleet.bridge import BridgeConfig
from fleet.bridgeproc import BridgeProcess
from fleet.records import Assignment, AssignmentReply, VehicleStatus
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from mission_io.geodesy import GeoFrame

FRAME = GeoFrame(47.397742, 8.545594, 488.0)
HOME_XY = (3.5, 2.5)


class Watch:
    def __init__(self, session, vehicle):
        import zenoh

        self.statuses, self.alive = [], []
        self.cond = threading.Condition()

        def on_status(s):
            with self.cond:
                self.statuses.append((time.monotonic(), VehicleStatus.from_json(s.payload.to_bytes())))
                self.cond.notify_all()

        def on_alive(s):
            with self.cond:
                self.alive.append((time.monotonic(), s.kind == zenoh.SampleKind.PUT))
                self.cond.notify_all()
        self.subs = [session.declare_subscriber(keys.status(vehicle), on_status),
                     session.liveliness().declare_subscriber(keys.alive(vehicle), on_alive, history=True)]

    def wait(self, pred, timeout=10.0):
        deadline = time.monotonic() + timeout
        with self.cond:
            while not pred():
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(left)
        return True

    def last(self):
        with self.cond:
            return self.statuses[-1][1]


@pytest.fixture(params=["ardupilot"])
def rig(request, tmp_path):
    from fleet.mock import MockFleet, RoverSpec

    lat, lon, alt = FRAME.to_wgs84(*HOME_XY)
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    flavour = request.param
    with MockFleet.spawn([RoverSpec(sysid=7, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                                    time_scale=3.0, flavour=flavour)]) as fleet:
        rover = fleet.rovers[0]
        cfg = BridgeConfig("ugv7", rover.url, 7, FRAME.lat_deg, FRAME.lon_deg, FRAME.alt_m, flavour=flavour,
                           zenoh=ZenohSettings(connect=(endpoint,)))
        watch = Watch(session, "ugv7")
        bridge = BridgeProcess.spawn(cfg, tmp_path / "bridge.log")
        try:
            yield session, watch, rover, bridge
        finally:
            rover.resume()
            bridge.close()
            session.close()


def test_status_rate_fields_token_and_heartbeat_loss(rig):
    session, watch, rover, bridge = rig
    assert watch.wait(lambda: any(put for _, put in watch.alive), 15), "no liveliness token"
    assert watch.wait(lambda: len(watch.statuses) >= 12 and watch.last().has_position)
    times = [t for t, _ in watch.statuses[-11:]]
    gaps = sorted(b - a for a, b in zip(times, times[1:]))
    assert gaps[len(gaps) // 2] <= 0.5  # >= 2 Hz: the median gap, so one stall of a loaded machine does not count
    st = watch.last()
    assert st.vehicle == "ugv7" and st.sysid == 7 and st.heartbeat_fresh and not st.armed
    assert abs(st.x_m - HOME_XY[0]) < 0.3 and abs(st.y_m - HOME_XY[1]) < 0.3
    assert st.latitude_deg == pytest.approx(FRAME.to_wgs84(*HOME_XY)[0], abs=1e-6)
    assert st.battery_remaining_pct is not None and st.mode
    assert st.last_heartbeat_ns > 0 and time.time_ns() - st.last_heartbeat_ns < 10e9
    # The autopilot hangs: the bridge (still running) drops the token and says so.
    t0 = time.monotonic()
    rover.hang()
    assert watch.wait(lambda: any(not put and t > t0 for t, put in watch.alive), 20)
    assert watch.wait(lambda: not watch.last().heartbeat_fresh, 20)
    assert bridge.alive()
    # ... and takes it again when the heartbeat comes back.
    t1 = time.monotonic()
    rover.resume()
    assert watch.wait(lambda: any(put and t > t1 for t, put in watch.alive), 20)


def test_a_bridge_over_a_serial_line_publishes_status_and_uploads(tmp_path):
    """The rover on a pseudo-terminal (a telemetry radio's view), the bridge given ``serial:DEVICE:BAUD``."""
    from fleet.mock import MockFleet, RoverSpec

    lat, lon, alt = FRAME.to_wgs84(*HOME_XY)
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    try:
        with MockFleet.spawn([RoverSpec(sysid=7, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                                        time_scale=3.0)], transport="serial") as fleet:
            url = f"serial:{fleet.rovers[0].device}:57600"
            cfg = BridgeConfig("ugv7", url, 7, FRAME.lat_deg, FRAME.lon_deg, FRAME.alt_m,
                               zenoh=ZenohSettings(connect=(endpoint,)))
            watch = Watch(session, "ugv7")
            bridge = BridgeProcess.spawn(cfg, tmp_path / "bridge.log")
            try:
                assert watch.wait(lambda: watch.statuses and watch.last().has_position
                                  and watch.last().gps_fix_type == 6, 20), "no status over the serial line"
                a = Assignment.of_route("ugv7", 1, [HOME_XY, (8.5, 2.5)], reason="test", sensor_range_m=5.0)
                replies = list(session.get(keys.mission("ugv7"), payload=a.to_json(), timeout=10.0))
                reply = AssignmentReply.from_json(replies[0].ok.payload.to_bytes())
                assert reply.ok and reply.items == 3, reply
            finally:
                bridge.close()
    finally:
        session.close()


@pytest.mark.parametrize("rig", ["ardupilot", "px4"], indirect=True)
def test_assignment_is_uploaded_verified_started_and_replied(rig):
    from mission_io import MavLink
    from mission_io.protocol import download_mission

    session, watch, rover, bridge = rig
    assert watch.wait(lambda: any(put for _, put in watch.alive), 15)
    wps = [HOME_XY, (8.5, 2.5), (8.5, 6.5)]
    a = Assignment.of_route("ugv7", 3, wps, surveillance=(2,), reason="test", sensor_range_m=5.0)
    replies = [r for r in session.get(keys.mission("ugv7"), payload=a.to_json(), timeout=10.0)]
    assert len(replies) == 1 and replies[0].ok is not None
    reply = AssignmentReply.from_json(replies[0].ok.payload.to_bytes())
    home_items = 1 if bridge.config.flavour == "ardupilot" else 0
    assert reply.ok and reply.started and reply.plan_version == 3 and reply.items == 3 + home_items
    # An independent link reads the mission back from the autopilot.
    with MavLink(rover.url, source_system=254) as link:
        link.wait_heartbeat(7, timeout=5)
        got = download_mission(link, 7)
    xy = [FRAME.from_wgs84(w.latitude_deg, w.longitude_deg) for w in got.waypoints]
    assert [tuple(round(c, 1) for c in p) for p in xy] == [tuple(map(float, p)) for p in wps]
    # The rover drives it and the bridge maps MISSION_ITEM_REACHED back to waypoint indices.
    assert watch.wait(lambda: watch.last().plan_version == 3 and watch.last().mission_finished, 60)
    assert watch.last().waypoint_reached == 2
    with watch.cond:
        driving = [s for _, s in watch.statuses if s.plan_version == 3]
    auto = {"ardupilot": {"AUTO"}, "px4": {"MISSION", "AUTO.MISSION"}}[bridge.config.flavour]
    assert any(s.armed and s.mode in auto for s in driving), {s.mode for s in driving}  # 1 Hz HEARTBEAT
    # A wrong assignment is refused with a reason, not a crash.
    bad = Assignment.of_route("other", 4, wps)
    r = [x for x in session.get(keys.mission("ugv7"), payload=bad.to_json(), timeout=5.0)][0]
    back = AssignmentReply.from_json(r.ok.payload.to_bytes())
    assert not back.ok and "sent to bridge 'ugv7'" in back.error


SKID_WPS = [(HOME_XY[0] + 2.0 * k, HOME_XY[1] + (0.4 if k % 2 else 0.0)) for k in range(40)]  # bends < WP_PIVOT_ANGLE


@contextmanager
def skid_bridge(tmp_path, model=None, **spec):
    """A mock rover (time scale 10, ``spec`` on top) behind a bridge for skid plans at 2 m/s (or
    ``model``'s), its token seen: (session, watch, rover)."""
    from fleet.mock import MockFleet, RoverSpec
    from mtusp.vehicle import VehicleModel

    lat, lon, alt = FRAME.to_wgs84(*HOME_XY)
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    try:
        with MockFleet.spawn([RoverSpec(sysid=7, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                                        time_scale=10.0, **spec)]) as fleet:
            rover = fleet.rovers[0]
            cfg = BridgeConfig("ugv7", rover.url, 7, FRAME.lat_deg, FRAME.lon_deg, FRAME.alt_m,
                               zenoh=ZenohSettings(connect=(endpoint,)),
                               vehicle_model=model or VehicleModel(steering="skid", speed_m_s=2.0))
            watch = Watch(session, "ugv7")
            bridge = BridgeProcess.spawn(cfg, tmp_path / "bridge.log")
            try:
                assert watch.wait(lambda: any(put for _, put in watch.alive), 15)
                yield session, watch, rover
            finally:
                bridge.close()
    finally:
        session.close()


def _assign_a_long_mission(session, wps, steering: str = "skid"):
    """Send plan v5 with ``wps`` to ugv7: the reply must come after the first window a rover of
    ``steering`` at 2 m/s gets (verified and started). Returns (the whole mission, that window's item count)."""
    from fleet.bridge import waypoint_map
    from fleet.window import first_items
    from mission_io import plan_to_missions

    a = Assignment.of_route("ugv7", 5, wps, surveillance=(10, len(wps) - 1), reason="test", sensor_range_m=5.0)
    mission = plan_to_missions(a.plan(), FRAME, "ardupilot")["ugv7"]
    wmap, _ = waypoint_map(mission, len(wps))
    expect = first_items(len(mission.items), wmap, wps, flavour="ardupilot", steering=steering, speed_m_s=2.0)
    assert expect < len(mission.items)
    replies = [r for r in session.get(keys.mission("ugv7"), payload=a.to_json(), timeout=20.0)]
    reply = AssignmentReply.from_json(replies[0].ok.payload.to_bytes())
    assert reply.ok and reply.started and reply.items == len(mission.items)
    assert reply.first_items == expect
    return mission, expect


def test_a_long_skid_mission_starts_on_its_first_items_and_the_rest_follows_while_it_drives(tmp_path):
    """fleet.window through the bridge: the reply comes after the first window (verified and started),
    the status counts the rover's items up to the whole mission, and the rover drives every
    waypoint in order to the end."""
    from mission_io import MavLink
    from mission_io.protocol import download_mission

    wps = SKID_WPS
    with skid_bridge(tmp_path) as (session, watch, rover):
        mission, expect = _assign_a_long_mission(session, wps)
        assert watch.wait(lambda: watch.last().plan_version == 5 and watch.last().mission_items == len(mission.items), 30)
        assert watch.wait(lambda: watch.last().mission_finished, 60)
        with watch.cond:
            mine = [s for _, s in watch.statuses if s.plan_version == 5]
        counts = [s.mission_items for s in mine]
        # the first window (if a status caught it: the rest takes 0.1 s at this time scale), then the whole
        assert set(counts) <= {expect, len(mission.items)} and counts == sorted(counts), counts
        reached = [s.waypoint_reached for s in mine]
        assert reached == sorted(reached) and reached[-1] == len(wps) - 1
        with MavLink(rover.url, source_system=254) as link:
            link.wait_heartbeat(7, timeout=5)
            got = download_mission(link, 7)
        assert len(got.items) == len(mission.items)


def test_a_long_car_mission_starts_on_its_first_items_like_a_skid_one(tmp_path):
    """Issue 21: a car survivor holds its new mission about as soon as a skid one: a first window,
    verified and started, longer than a skid rover's only by the drive to its waypoint
    CAR_UNDER_WAY, after which the rest goes up; the car drives every waypoint to the end."""
    from fleet.window import CAR_UNDER_WAY
    from mtusp.vehicle import VehicleModel

    wps = [(HOME_XY[0] + 0.5 * k, HOME_XY[1] + 2.0 * math.sin(k / 12.0)) for k in range(80)]   # curvature < 1/3 m
    car = VehicleModel(steering="car", turn_radius_m=1.0, speed_m_s=2.0)
    with skid_bridge(tmp_path, model=car, frame="car") as (session, watch, rover):
        mission, first = _assign_a_long_mission(session, wps, steering="car")
        assert watch.wait(lambda: watch.last().plan_version == 5 and watch.last().mission_items == len(mission.items), 30)
        assert watch.wait(lambda: watch.last().plan_version == 5 and watch.last().mission_finished, 60)
        with watch.cond:
            reached = [s.waypoint_reached for _, s in watch.statuses if s.plan_version == 5]
        assert reached == sorted(reached) and reached[-1] == len(wps) - 1
        with watch.cond:   # the rest came once it was under way: it held the window until then
            window = [s.waypoint_reached for _, s in watch.statuses
                      if s.plan_version == 5 and s.mission_items == first]
        assert window and max(window) >= CAR_UNDER_WAY - 1, window


def test_a_rover_that_finished_its_first_items_before_the_rest_was_in_is_started_again(tmp_path):
    """The rover takes 3 s an item, 150 times what fleet.window assumes, so it finishes its first
    window ("Mission Complete") long before the rest is in. The bridge starts it again from the
    first item it lacked, and it drives every waypoint to the end. (Without that start it stays
    at the window's end: this test then fails.)"""
    wps = SKID_WPS
    with skid_bridge(tmp_path, upload_item_interval_ms=3000.0) as (session, watch, _):
        a = Assignment.of_route("ugv7", 6, wps, surveillance=(39,), reason="test", sensor_range_m=5.0)
        replies = [r for r in session.get(keys.mission("ugv7"), payload=a.to_json(), timeout=30.0)]
        reply = AssignmentReply.from_json(replies[0].ok.payload.to_bytes())
        assert reply.ok and reply.started and reply.first_items < reply.items
        window_end = reply.first_items - 2      # the waypoint of the window's last item (seq 0 is home)
        # it stops at the end of its window while the rest goes up ...
        assert watch.wait(lambda: watch.last().plan_version == 6 and watch.last().waypoint_reached == window_end
                          and watch.last().mission_items < reply.items, 60), watch.last()
        # ... and, once the rest is in, drives on to the end
        assert watch.wait(lambda: watch.last().mission_items == reply.items, 60)
        assert watch.wait(lambda: watch.last().mission_finished, 60)
        assert watch.last().waypoint_reached == len(wps) - 1


def test_the_bridge_command_line_round_trips_its_config():
    """What a survey passes to a bridge process is what the process runs with (``--whole-missions`` too)."""
    import argparse

    from fleet.bridge import add_arguments, command_line, config_from_args
    from mtusp.vehicle import VehicleModel

    for first_window in (True, False):
        cfg = BridgeConfig("ugv3", "udpout:127.0.0.1:14550", 3, -35.25, 149.5, 28.0, bearing_deg=45.0,
                           vehicle_model=VehicleModel(steering="skid", speed_m_s=1.5), keep_params=True,
                           first_window=first_window, zenoh=ZenohSettings(connect=("tcp/127.0.0.1:7447",)))
        parser = argparse.ArgumentParser()
        add_arguments(parser)
        back = config_from_args(parser.parse_args(command_line(cfg)))
        assert back.first_window is first_window
        assert (back.vehicle, back.url, back.sysid, back.keep_params) == ("ugv3", cfg.url, 3, True)
        assert (back.origin_lat_deg, back.origin_lon_deg, back.bearing_deg) == (-35.25, 149.5, 45.0)
        assert back.vehicle_model == cfg.vehicle_model and back.zenoh.connect == cfg.zenoh.connect


@pytest.mark.parametrize("rig", ["ardupilot", "px4"], indirect=True)
def test_hold_and_resume_over_zenoh_stop_the_rover_and_drive_on_with_its_mission(rig):
    from fleet.commands import HoldAction, HoldCommand, send_command

    session, watch, rover, bridge = rig
    assert watch.wait(lambda: any(put for _, put in watch.alive), 15)
    wps = [HOME_XY, (40.0, 2.5), (40.0, 30.0)]
    a = Assignment.of_route("ugv7", 5, wps, reason="test", sensor_range_m=5.0)
    reply = AssignmentReply.from_json([r for r in session.get(keys.mission("ugv7"), payload=a.to_json(),
                                                              timeout=10.0)][0].ok.payload.to_bytes())
    assert reply.ok and reply.started
    assert watch.wait(lambda: (watch.last().ground_speed_m_s or 0) > 0.5, 20)
    held = send_command(session, HoldCommand(vehicle="ugv7", action=HoldAction.HOLD, reason="test"), timeout_s=5)
    assert held.ok and held.method == "mode", held        # Rover 4.7 and the mock refuse DO_PAUSE_CONTINUE
    t_held = time.monotonic()
    assert watch.wait(lambda: watch.statuses[-1][0] > t_held + 0.5 and watch.last().held
                      and (watch.last().ground_speed_m_s or 0) < 0.05, 10)
    x_held = watch.last().x_m
    assert watch.wait(lambda: watch.statuses[-1][0] > t_held + 1.5, 10)
    assert abs(watch.last().x_m - x_held) < 0.05 and watch.last().armed and not watch.last().mission_finished
    again = send_command(session, HoldCommand(vehicle="ugv7", action="hold"), timeout_s=5)
    assert again.ok and again.method == "mode"            # already held: nothing sent, still held
    resumed = send_command(session, HoldCommand(vehicle="ugv7", action=HoldAction.RESUME), timeout_s=5)
    assert resumed.ok and resumed.method == "mode"
    assert watch.wait(lambda: not watch.last().held and watch.last().x_m > x_held + 1.0, 20)
    assert watch.last().plan_version == 5 and watch.last().waypoint_reached == 0   # on to waypoint 1, not restarted
    from fleet.commands import CommandReply

    wrong = HoldCommand(vehicle="ugv9", action="hold").to_json()
    bad = CommandReply.from_json([r for r in session.get(keys.command("ugv7"), payload=wrong, timeout=5.0)][0]
                                 .ok.payload.to_bytes())
    assert not bad.ok and "sent to bridge 'ugv7'" in bad.error


@pytest.mark.parametrize("rig", ["ardupilot"], indirect=True)
def test_a_new_mission_sent_held_to_a_driving_rover_is_not_started_until_resumed(rig):
    """Live separation holds a rover before the start of its new mission (``held``, no ``start``); a
    rover driving its old mission is stopped for the upload and must stay stopped (it used to be
    restarted, as for any replacement, and drove into the rover it was held for)."""
    from fleet.commands import HoldAction, HoldCommand, send_command

    session, watch, rover, bridge = rig
    assert watch.wait(lambda: any(put for _, put in watch.alive), 15)

    def assign(a):
        return AssignmentReply.from_json([r for r in session.get(keys.mission("ugv7"), payload=a.to_json(),
                                                                 timeout=10.0)][0].ok.payload.to_bytes())

    assert assign(Assignment.of_route("ugv7", 5, [HOME_XY, (40.0, 2.5), (40.0, 30.0)], reason="test",
                                      sensor_range_m=5.0)).started
    assert watch.wait(lambda: (watch.last().ground_speed_m_s or 0) > 0.5, 20)
    again = dataclasses.replace(Assignment.of_route("ugv7", 6, [(0.0, 30.0), (30.0, 30.0)], reason="test",
                                                    sensor_range_m=5.0), start=False, held=True)
    reply = assign(again)
    assert reply.ok and not reply.started, reply
    t_up = time.monotonic()
    assert watch.wait(lambda: watch.statuses[-1][0] > t_up + 1.0, 10)
    st = watch.last()
    assert st.plan_version == 6 and st.held and (st.ground_speed_m_s or 0) < 0.05 and st.mode != "AUTO", st
    resumed = send_command(session, HoldCommand(vehicle="ugv7", action=HoldAction.RESUME), timeout_s=5)
    assert resumed.ok and resumed.method == "not_started"
    assert watch.wait(lambda: not watch.last().held and watch.last().mode == "AUTO"
                      and (watch.last().ground_speed_m_s or 0) > 0.5, 20)


def _drive_at(url: str, sysid: int, lat_deg: float, lon_deg: float):
    """Arm the mock rover and send it (GUIDED, DO_REPOSITION) to a point, as a ground station would."""
    import os

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(url, source_system=246, source_component=190, dialect="ardupilotmega")
    conn.mav.heartbeat_send(6, 8, 0, 0, 0)
    for command, send in ((400, lambda: conn.mav.command_long_send(sysid, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)),
                          (192, lambda: conn.mav.command_int_send(sysid, 1, 0, 192, 0, 0, -1, 1, 0, 0,
                                                                  int(lat_deg * 1e7), int(lon_deg * 1e7), 0))):
        send()
        ack = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=3,
                              condition=f"COMMAND_ACK.command=={command}")
        assert ack is not None and ack.result == 0, (command, ack)
    return conn


def test_a_collision_of_two_mock_rovers_is_the_bridges_fault(tmp_path):
    """Two rovers of one mock fleet (contact on) driven at each other: the bridge of one carries the
    autopilot's "Collision ..." STATUSTEXT as its status' fault, and the rover stands in HOLD."""
    from fleet.mock import MockFleet, RoverSpec

    a, b = FRAME.to_wgs84(*HOME_XY), FRAME.to_wgs84(HOME_XY[0] + 10.0, HOME_XY[1])
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    specs = [RoverSpec(sysid=7, home_lat_deg=a[0], home_lon_deg=a[1], home_alt_m=a[2], time_scale=5.0),
             RoverSpec(sysid=8, home_lat_deg=b[0], home_lon_deg=b[1], home_alt_m=b[2], time_scale=5.0)]
    conns = []
    try:
        with MockFleet.spawn(specs, contact=True) as fleet:
            cfg = BridgeConfig("ugv7", fleet.rovers[0].url, 7, FRAME.lat_deg, FRAME.lon_deg, FRAME.alt_m,
                               zenoh=ZenohSettings(connect=(endpoint,)))
            watch = Watch(session, "ugv7")
            bridge = BridgeProcess.spawn(cfg, tmp_path / "bridge.log")
            try:
                assert watch.wait(lambda: watch.statuses and watch.last().has_position, 15)
                assert watch.last().fault == ""
                conns = [_drive_at(fleet.rovers[0].url, 7, b[0], b[1]), _drive_at(fleet.rovers[1].url, 8, a[0], a[1])]
                assert watch.wait(lambda: watch.last().fault != "", 20), "no fault in the bridge's status"
                st = watch.last()
                assert st.fault.startswith("Collision with system 8, centres 0.6"), st.fault
                assert watch.wait(lambda: watch.last().mode == "HOLD" and watch.last().ground_speed_m_s == 0, 5)
                # met near half-way (the second rover starts a moment later, more so on a loaded machine),
                # and stopped there: not driven through the other towards its goal 10 m on
                assert HOME_XY[0] + 3.0 < watch.last().x_m < HOME_XY[0] + 7.0
            finally:
                bridge.close()
    finally:
        for conn in conns:
            conn.close()
        session.close()


def test_a_rover_whose_heartbeat_names_another_flavour_gets_no_mission(tmp_path):
    """The bridge is told ArduPilot, the rover is PX4: the assignment is refused naming both (the
    same heartbeat check as ``mtusp upload``: mission_io.handover.check_flavour), nothing uploaded."""
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.link import MavLink
    from mission_io.protocol import download_mission

    lat, lon, alt = FRAME.to_wgs84(*HOME_XY)
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    try:
        with MockFleet.spawn([RoverSpec(sysid=7, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                                        flavour="px4")]) as fleet:
            cfg = BridgeConfig("ugv7", fleet.rovers[0].url, 7, FRAME.lat_deg, FRAME.lon_deg, FRAME.alt_m,
                               flavour="ardupilot", zenoh=ZenohSettings(connect=(endpoint,)))
            watch = Watch(session, "ugv7")
            bridge = BridgeProcess.spawn(cfg, tmp_path / "bridge.log")
            try:
                assert watch.wait(lambda: any(put for _, put in watch.alive), 15), "no liveliness token"
                a = Assignment.of_route("ugv7", 1, [HOME_XY, (8.5, 2.5)], reason="test", sensor_range_m=5.0, start=True)
                replies = list(session.get(keys.mission("ugv7"), payload=a.to_json(), timeout=10.0))
                reply = AssignmentReply.from_json(replies[0].ok.payload.to_bytes())
                assert not reply.ok and "heartbeat says px4" in reply.error and "encoded for ardupilot" in reply.error
            finally:
                bridge.close()
            with MavLink(fleet.rovers[0].url) as link:
                link.wait_heartbeat(7, timeout=5.0)
                assert download_mission(link, 7, timeout_s=0.5).items == ()
    finally:
        session.close()


def test_a_bridge_started_before_its_router_waits_and_connects_when_it_comes(tmp_path):
    """Issue 26: a bridge whose router is not up yet does not exit: it says it waits (naming the
    endpoint), leaves its rover alone, and is on Zenoh (status, token) once the router is there."""
    from fleet.mock import MockFleet, RoverSpec
    from fleet.router import RouterProcess
    from fleet.zconfig import free_tcp_port

    lat, lon, alt = FRAME.to_wgs84(*HOME_XY)
    endpoint = loopback_endpoint(free_tcp_port())
    client = ZenohSettings(mode="client", connect=(endpoint,), listen=())
    log_path = tmp_path / "bridge.log"
    with MockFleet.spawn([RoverSpec(sysid=7, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt)]) as fleet:
        cfg = BridgeConfig("ugv7", fleet.rovers[0].url, 7, FRAME.lat_deg, FRAME.lon_deg, FRAME.alt_m, zenoh=client)
        bridge = BridgeProcess.spawn(cfg, log_path)
        try:
            deadline = time.monotonic() + 30
            while "waiting for its zenoh router" not in log_path.read_text():
                assert bridge.alive(), log_path.read_text()
                assert time.monotonic() < deadline, log_path.read_text()
                time.sleep(0.1)
            assert endpoint.split("/", 1)[1] in log_path.read_text()
            assert bridge.alive()
            with RouterProcess((endpoint,)):
                session = open_session(client)
                try:
                    watch = Watch(session, "ugv7")
                    assert watch.wait(lambda: watch.statuses and any(p for _, p in watch.alive), timeout=30), \
                        log_path.read_text()
                    status = watch.last()
                    assert status.heartbeat_fresh and status.plan_version == 0 and not status.armed
                finally:
                    session.close()
            assert "zenoh router reached after" in log_path.read_text()
        finally:
            bridge.close()
