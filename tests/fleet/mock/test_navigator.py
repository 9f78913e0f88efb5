"""Driving a mission in AUTO: each item reached in order, a time scale, holding at its end, an upload while
driving, DO_JUMP, hold times and speed changes."""

from __future__ import annotations

import time

from fleet.mock import MockFleet, RoverSpec
from fleet.mock.items import MissionItem
from fleet.mock.navigator import Kinematics, Navigator


LAT, LON = 47.3977, 8.5456
LAT_E7, LON_E7 = 473977000, 85456000


def wp(seq: int, frame: int = 6, params=(0.0, 0.0, 0.0, 0.0), z: float = 0.0, command: int = 16,
       x: int = LAT_E7, y: int = LON_E7) -> MissionItem:
    return MissionItem(seq=seq, frame=frame, command=command, param1=params[0], param2=params[1],
                       param3=params[2], param4=params[3], x=x, y=y, z=z)


def _run(items: list[MissionItem], first_index: int = 1, seconds: float = 1000.0) -> list[tuple]:
    events: list[tuple] = []
    nav = Navigator(first_index=first_index, acceptance_radius_m=1.0, items=lambda: items,
                    emit=lambda event, **f: events.append((event, f.get("index"), f.get("speed_m_s"))))
    kin = Kinematics(lat_e7=float(LAT_E7), lon_e7=float(LON_E7), alt_m=0.0, speed_m_s=2.0)
    nav.start(kin)
    for _ in range(int(seconds / 0.5)):
        nav.step(kin, 0.5, can_move=True)
    return events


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


def test_navigator_do_jump_repeats_and_do_change_speed_applies():
    north = [wp(i, x=LAT_E7 + 100 * i) for i in range(4)]       # 1.1 m apart
    jump = MissionItem(seq=4, frame=0, command=177, param1=2, param2=2)   # back to 2, twice
    speed = MissionItem(seq=1, frame=0, command=178, param1=1, param2=4.0)
    items = [north[0], speed, north[1], north[2], jump, north[3]]
    events = _run(items)
    visited = [index for kind, index, _ in events if kind == "nav"]
    assert visited == [2, 3, 2, 3, 2, 3, 5]
    assert ("speed", None, 4.0) in events
    assert events[-1][0] == "complete"


def test_navigator_hold_time_delays_the_next_item():
    items = [wp(0), wp(1, x=LAT_E7 + 10_000, params=(30.0, 0, 0, 0)), wp(2, x=LAT_E7 + 20_000)]  # 111 m legs
    events = _run(items, seconds=100.0)     # 55 s + 30 s hold + 55 s > 100 s
    kinds = [(k, i) for k, i, _ in events]
    assert ("item_done", 1) in kinds and ("complete", None) not in kinds
    assert kinds.index(("reached", 1)) < kinds.index(("item_done", 1))
