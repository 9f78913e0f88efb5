"""Driving a mission in AUTO with a time scale, and holding at its end."""

from __future__ import annotations

import time

import pytest

from fleet.mock import MockFleet, MockSpecError, RoverSpec

LAT, LON = 47.3977, 8.5456


def test_time_scaled_mission_reaches_each_item_then_holds(gcs):
    # 40 m north at 2 m/s is 23 s of simulated time with 1 m/s/s ramps; at 20x about a second.
    spec = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=20.0, speed_m_s=2.0,
                     acceptance_radius_m=1.0, battery_s=80.0)
    with MockFleet.spawn([spec]) as fleet:
        g = gcs(fleet.rovers[0].url)
        north_40m = LAT + 40.0 / 111_319.5
        items = [g.item(1, 0, LAT, LON, current=1), g.item(1, 1, north_40m, LON),
                 g.item(1, 2, north_40m, LON + 20.0 / 75_000)]
        assert g.upload(1, items)[0] == 0
        assert g.command(1, 400, 1).result == 0
        t0 = time.monotonic()
        assert g.command(1, 300).result == 0                       # MISSION_START
        first = g.recv("MISSION_ITEM_REACHED", 4, sysid=1)
        t_first = time.monotonic() - t0
        second = g.recv("MISSION_ITEM_REACHED", 4, sysid=1)
        assert (first.seq, second.seq) == (1, 2)
        assert 0.6 < t_first < 2.5, t_first
        done = g.recv("STATUSTEXT", 3, cond=lambda m: m.text == "Mission Complete", sysid=1)
        assert done is not None
        current = g.recv("MISSION_CURRENT", 2, sysid=1)
        assert current.mission_state == 5 and current.seq == 2 and current.total == 2    # COMPLETE
        hb = g.recv("HEARTBEAT", 2, sysid=1)
        assert hb.custom_mode == 10 and hb.base_mode & 128            # still AUTO, still armed: holding
        a = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        time.sleep(0.4)
        g.drain()
        b = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        assert (a.x, a.y) == (b.x, b.y) and b.vx == 0 and b.vy == 0
        assert 38.0 < b.x < 41.0 and 17.0 < b.y < 21.0                # within the acceptance radius
        battery = g.recv("SYS_STATUS", 2, sysid=1).battery_remaining
        assert 15 <= battery <= 65      # 40 s of 80 s driving, counted in whole simulation steps (4 s at 20x)


def test_spec_is_validated_where_it_enters():
    with pytest.raises(MockSpecError, match="sysid"):
        RoverSpec(sysid=0, home_lat_deg=LAT, home_lon_deg=LON)
    with pytest.raises(MockSpecError, match="home_lat_deg"):
        RoverSpec(sysid=1, home_lat_deg=95.0, home_lon_deg=LON)
    with pytest.raises(MockSpecError, match="time_scale"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=0)
    with pytest.raises(MockSpecError, match="flavour"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, flavour="inav")
    with pytest.raises(MockSpecError, match="loss"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, loss=1.0)
    with pytest.raises(MockSpecError, match="in_place"):
        RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, flavour="px4", upload_commit="in_place")
    with pytest.raises(MockSpecError, match="sysids must differ"):
        MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON)] * 2)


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


def test_rover_group_in_your_own_asyncio_loop():
    import asyncio
    import os

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from fleet.mock import RoverGroup

    async def scenario():
        group = RoverGroup([RoverSpec(sysid=4, home_lat_deg=LAT, home_lon_deg=LON)], transport="udp",
                           host="127.0.0.1", port=0, signing_key=None)
        task = asyncio.create_task(group.run())
        port = await group.started()
        loop = asyncio.get_running_loop()
        got: asyncio.Queue = asyncio.Queue()
        parser = mavlink.MAVLink(None, 245, 190)

        class Client(asyncio.DatagramProtocol):
            def datagram_received(self, data, addr):
                for msg in parser.parse_buffer(data) or []:
                    got.put_nowait(msg)

        transport, _ = await loop.create_datagram_endpoint(Client, remote_addr=("127.0.0.1", port))
        try:
            transport.sendto(parser.heartbeat_encode(6, 8, 0, 0, 0).pack(parser))
            while True:
                msg = await asyncio.wait_for(got.get(), 3)
                if msg.get_type() == "HEARTBEAT":
                    return msg
        finally:
            transport.close()
            group.stop()
            await asyncio.wait_for(task, 3)

    hb = asyncio.run(scenario())
    assert hb.get_srcSystem() == 4 and hb.type == 10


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


def test_upload_while_driving_restarts_the_command_at_the_same_index(gcs):
    """Rover's mission change detector: the new item at the current index is driven to next."""
    north = 200.0 / 111_319.5
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=5.0)]) as fleet:
        g = gcs(fleet.rovers[0].url)
        far = [g.item(1, 0, LAT, LON, current=1), g.item(1, 1, LAT + north, LON), g.item(1, 2, LAT + 2 * north, LON)]
        assert g.upload(1, far)[0] == 0
        assert g.command(1, 400, 1).result == 0
        assert g.command(1, 300).result == 0
        assert g.recv("STATUSTEXT", 2, cond=lambda m: m.text == "Mission: 1 WP", sysid=1) is not None
        east = 10.0 / 75_000
        new = [g.item(1, 0, LAT, LON, current=1), g.item(1, 1, LAT, LON + east), g.item(1, 2, LAT, LON + 2 * east)]
        assert g.upload(1, new)[0] == 0
        text = g.recv("STATUSTEXT", 2, cond=lambda m: "mission changed" in m.text, sysid=1)
        assert text is not None and text.text == "Auto mission changed, restarted command" and text.severity == 2
        assert g.recv("MISSION_ITEM_REACHED", 6, sysid=1).seq == 1     # the new item 1, 10 m east
        p = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        assert abs(p.x) < 3.0 and p.y > 7.0


def test_mission_rtl_hold_time_and_speed_change_with_rovers_texts(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, time_scale=20.0)]) as fleet:
        g = gcs(fleet.rovers[0].url)
        items = [g.item(1, 0, LAT, LON, current=1),
                 g.item(1, 1, LAT + 20.0 / 111_319.5, LON, params=(2.0, 0.0, 0.0, 0.0)),   # hold 2 s
                 g.item(1, 2, 0, 0, frame=2, command=178, params=(1.0, 4.0, -1.0, 0.0)),  # 4 m/s
                 g.item(1, 3, 0, 0, frame=2, command=20)]                                   # RTL
        assert g.upload(1, items)[0] == 0
        assert g.command(1, 400, 1).result == 0
        assert g.command(1, 176, 1, 10).result == 0                     # AUTO starts it
        texts = []
        deadline = time.monotonic() + 6
        while "Mission Complete" not in texts and time.monotonic() < deadline:
            m = g.recv("STATUSTEXT", 1, sysid=1)
            if m is not None:
                texts.append(m.text)
        assert texts[texts.index("Mission: 1 WP"):] == [
            "Mission: 1 WP", "Reached waypoint #1. Loiter for 2 seconds", "speed: 4.0 m/s", "Mission: 3 RTL",
            "Mission Complete"], texts
        hb = g.recv("HEARTBEAT", 2, sysid=1)
        assert hb.custom_mode == 10                                     # RTL ran inside AUTO
        p = g.recv("LOCAL_POSITION_NED", 2, sysid=1)
        assert abs(p.x) < 1.5 and abs(p.y) < 0.5
