"""Commands on the wire: every COMMAND_LONG acknowledged, requests answered, guided items, MISSION_START,
MISSION_SET_CURRENT, RTL and DO_REPOSITION."""

from __future__ import annotations

from fleet.mock import MockFleet, RoverSpec


LAT, LON = 47.3977, 8.5456


def test_requests_answered_every_command_acknowledged_message_interval(ardupilot, gcs):
    g = gcs(ardupilot.url)
    assert g.command(1, 512, 148).result == 0                       # REQUEST_MESSAGE AUTOPILOT_VERSION
    version = g.recv("AUTOPILOT_VERSION", 2, sysid=1)
    assert version.capabilities & 4 and version.capabilities & 8192     # MISSION_INT, MAVLINK2
    assert g.command(1, 512, 242).result == 0                       # HOME_POSITION
    home = g.recv("HOME_POSITION", 2, sysid=1)
    assert (home.latitude, home.longitude, home.altitude) == (round(LAT * 1e7), round(LON * 1e7), 488250)
    assert g.command(1, 31000).result == 3                          # unknown: MAV_RESULT_UNSUPPORTED
    assert g.command(1, 511, 33, 50_000).result == 0                # GLOBAL_POSITION_INT at 20 Hz
    g.drain()
    fast = g.collect("GLOBAL_POSITION_INT", 1.0, sysid=1)
    assert g.command(1, 511, 33, -1).result == 0                    # ... then off
    g.drain()
    off = g.collect("GLOBAL_POSITION_INT", 0.6, sysid=1)
    assert g.command(1, 511, 33, 0).result == 0                     # back to the default 5 Hz
    assert len(fast) >= 12 and len(off) == 0


def test_items_outside_an_upload_and_guided_waypoints(ardupilot, gcs):
    g = gcs(ardupilot.url)
    g.mav.send(g.item(1, 1, LAT, LON))                                   # no upload open
    assert g.recv("MISSION_ACK", 2, sysid=1).type == 1                   # MAV_MISSION_ERROR
    g.mav.send(g.item(1, 0, LAT + 1e-4, LON, current=2))                # guided waypoint, not in GUIDED
    assert g.recv("MISSION_ACK", 2, sysid=1).type == 1
    assert g.command(1, 176, 1, 15).result == 0                          # GUIDED
    g.mav.send(g.item(1, 0, LAT + 1e-4, LON, current=2))
    assert g.recv("MISSION_ACK", 2, sysid=1).type == 0
    assert g.command(1, 176, 1, 4).result == 0                           # back to HOLD


def test_set_current_rtl_and_guided_reposition(gcs):
    spec = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=20.0, speed_m_s=2.0)
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        wps = [LAT + k * 10.0 / 111_319.5 for k in range(4)]           # 10 m apart
        assert g.upload(1, [g.item(1, i, lat, LON, current=int(i == 0)) for i, lat in enumerate(wps)])[0] == 0
        g.mav.mission_set_current_send(1, 1, 3)                         # MISSION_SET_CURRENT
        assert g.recv("MISSION_CURRENT", 2, cond=lambda m: m.seq == 3, sysid=1) is not None
        assert g.command(1, 224, 9).result == 2                          # DO_SET_MISSION_CURRENT 9: DENIED
        assert g.command(1, 224, 2).result == 0
        assert g.recv("MISSION_CURRENT", 2, cond=lambda m: m.seq == 2, sysid=1) is not None
        assert g.command(1, 400, 1).result == 0
        assert g.command(1, 176, 1, 10).result == 0                      # AUTO resumes at item 2
        assert g.recv("MISSION_ITEM_REACHED", 4, sysid=1).seq == 2
        assert g.command(1, 20).result == 0                              # NAV_RETURN_TO_LAUNCH
        assert g.recv("HEARTBEAT", 2, cond=lambda m: m.custom_mode == 11, sysid=1) is not None
        home = g.recv("LOCAL_POSITION_NED", 4, cond=lambda m: abs(m.x) < 1.5 and m.vx == 0, sysid=1)
        assert home is not None
        g.mav.command_int_send(1, 1, 0, 192, 0, 0, -1, 1, 0, 0, int(wps[1] * 1e7), int(LON * 1e7), 0)
        assert g.recv("COMMAND_ACK", 2, cond=lambda m: m.command == 192, sysid=1).result == 0
        assert g.recv("HEARTBEAT", 2, cond=lambda m: m.custom_mode == 15, sysid=1) is not None   # GUIDED
        there = g.recv("LOCAL_POSITION_NED", 4, cond=lambda m: m.x > 8.5 and m.vx == 0, sysid=1)
        assert there is not None and there.x < 10.5


def test_mission_start_in_auto_changes_nothing_hold_set_current_auto_restarts(gcs):
    """ArduPilot Rover: MISSION_START is only "set mode AUTO". After "Mission Complete" and a new
    upload it does nothing; HOLD, MISSION_SET_CURRENT 1, AUTO runs the new mission."""
    east_10m = 10.0 / 75_000
    specs = [RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=20.0),
             RoverSpec(sysid=2, home_lat_deg=LAT, home_lon_deg=LON, time_scale=20.0, mission_start_restarts=True)]
    with MockFleet.spawn(specs) as fleet:
        faithful, lenient = (gcs(r.url) for r in fleet.rovers)
        for g, sysid in ((faithful, 1), (lenient, 2)):
            first = [g.item(sysid, 0, LAT, LON, current=1), g.item(sysid, 1, LAT + 10.0 / 111_319.5, LON)]
            assert g.upload(sysid, first)[0] == 0
            assert g.command(sysid, 400, 1).result == 0
            assert g.command(sysid, 300).result == 0
            assert g.recv("STATUSTEXT", 4, cond=lambda m: m.text == "Mission Complete", sysid=sysid)
            second = [g.item(sysid, 0, LAT, LON, current=1), g.item(sysid, 1, LAT, LON + east_10m)]
            assert g.upload(sysid, second)[0] == 0
            assert g.command(sysid, 300).result == 0                    # accepted ...
        assert faithful.recv("MISSION_ITEM_REACHED", 1.2, sysid=1) is None   # ... and nothing happens
        assert lenient.recv("MISSION_ITEM_REACHED", 3, sysid=2).seq == 1      # the opt-in restarts
        g = faithful
        assert g.command(1, 176, 1, 4).result == 0                          # HOLD
        g.mav.mission_set_current_send(1, 1, 1)
        assert g.recv("MISSION_CURRENT", 2, cond=lambda m: m.seq == 1, sysid=1) is not None
        assert g.command(1, 176, 1, 10).result == 0                         # AUTO
        assert g.recv("MISSION_ITEM_REACHED", 3, sysid=1).seq == 1
        east = g.recv("LOCAL_POSITION_NED", 2, sysid=1).y
        assert 7.0 < east < 10.5


def test_a_command_the_mock_does_not_implement_is_unsupported_as_on_ardupilot(bench):
    assert bench().command(31000).result == 3                       # MAV_RESULT_UNSUPPORTED


def test_change_speed_ardupilot_only_in_auto_px4_any_positive_speed(bench):
    ap = bench()
    assert ap.command(178, 1, 1.5, -1).result == 4                  # FAILED: not in AUTO (Rover 4.7 SITL)
    px4 = bench(flavour="px4")
    assert px4.command(178, 1, 0.0, -1).result == 2                 # DENIED: no speed
    assert px4.command(178, 1, 1.5, -1).result == 0 and px4.rover.kin.speed_m_s == 1.5


def test_a_requested_message_follows_its_ack_and_an_unknown_one_fails(bench):
    b = bench()
    ack = b.command(512, 148)                                       # REQUEST_MESSAGE AUTOPILOT_VERSION
    assert ack.result == 0 and [m.get_type() for m in ack.after] == ["AUTOPILOT_VERSION"]
    home = b.command(410)                                           # GET_HOME_POSITION
    assert home.result == 0 and [m.get_type() for m in home.after] == ["HOME_POSITION"]
    assert b.command(512, 9999).result == 4 and b.command(512, 9999).after == []


def test_set_home_here_or_at_a_position_and_a_position_off_the_globe_is_denied(bench):
    b = bench()
    assert b.command(179, 0, 0, 0, 0, 47.5, 8.25, 500.0).result == 0
    assert b.rover.home == (475000000, 82500000, 500.0)
    assert b.command(179, 0, 0, 0, 0, 91.0, 8.25, 0.0).result == 2  # DENIED
    assert b.command(179, 1).result == 0 and b.rover.home[:2] == (473977000, 85456000)


def test_an_unknown_mode_is_failed_with_a_text_on_ardupilot_and_unsupported_on_px4(bench):
    ap = bench()
    ack = ap.command(176, 1, 42)
    assert ack.result == 4 and any(m.get_type() == "STATUSTEXT" and m.text == "No such mode 42" for m in ack.after)
    assert bench(flavour="px4").command(176, 1, 9, 9).result == 3
    assert ap.command(176, 0, 4).result == 3                        # custom mode flag not set
