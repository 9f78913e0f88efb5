"""The project's own mission client (``mission_io`` and ``mtusp upload``/``download``) on the mock
rover and on ArduPilot Rover 4.7 SITL, with MAVSDK as an independent reader of the result."""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
import time

from mission_io.items import Mission, Waypoint
from mission_io.link import MavLink
from mission_io.protocol import (clear_mission, compare_missions, download_mission, start_mission, upload_mission,
                                 verify_mission)
from mission_io.wpl import read_wpl
from mtusp.app import main

STEP = dict(timeout_s=1.0, retries=3, heartbeat_timeout_s=5.0)


def _here(link: MavLink, sysid: int, timeout_s: float = 5.0) -> tuple[float, float]:
    """Where the vehicle is now (earlier tests may have driven it away from home)."""
    got: list = []
    handle = link.subscribe(sysid, lambda m: got.append(m) if m.get_type() == "GLOBAL_POSITION_INT" else None)
    try:
        deadline = time.monotonic() + timeout_s
        while not got and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        link.unsubscribe(handle)
    assert got, "no GLOBAL_POSITION_INT"
    return got[-1].lat * 1e-7, got[-1].lon * 1e-7


def _square(lat: float, lon: float, side_m: float, vid: str = "ugv1") -> Mission:
    dlat = side_m / 111_195.0
    dlon = side_m / (111_195.0 * math.cos(math.radians(lat)))
    corners = [(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)]
    wps = [Waypoint(lat + a * dlat, lon + b * dlon, 0.0, 2.0 if i == 0 else None, 1.0 if i == 2 else 0.0)
           for i, (a, b) in enumerate(corners)]
    return Mission.from_waypoints(vid, wps, "ardupilot")


@contextlib.asynccontextmanager
async def _mavsdk_system(vehicle):
    """MAVSDK as a ground station on the vehicle's other port: its system once connected and known
    as ArduPilot (20 s at most)."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(vehicle.mavsdk_url)
        deadline = time.monotonic() + 20
        while True:
            systems = [s for s in await mavsdk.get_systems() if await s.get_system_id() == vehicle.sysid]
            if systems and await systems[0].is_connected() and (
                    await systems[0].autopilot_type()).name == "ARDUPILOT":
                break
            assert time.monotonic() < deadline, "MAVSDK did not discover the vehicle"
            await asyncio.sleep(0.1)
        yield systems[0]


def test_upload_read_back_verify_start_and_drive(vehicle):
    with MavLink(vehicle.url) as link:
        hb = link.wait_heartbeat(vehicle.sysid, 5.0)
        assert hb.flavour == "ardupilot"
        mission = _square(*_here(link, vehicle.sysid), 15.0)
        result = upload_mission(link, vehicle.sysid, mission, **STEP)
        assert result.verified and result.items == len(mission.items) and not result.ack_lost
        assert result.float_requests == len(mission.items)          # ArduPilot asks with MISSION_REQUEST
        back = download_mission(link, vehicle.sysid, timeout_s=1.0, retries=3)
        assert back.flavour == "ardupilot" and len(back.items) == len(mission.items)
        assert compare_missions(mission, list(back.items), skip_home=True) == ""
        assert verify_mission(link, vehicle.sysid, mission, timeout_s=1.0, retries=3) == ""
        reached: list[int] = []
        handle = link.subscribe(vehicle.sysid, lambda m: reached.append(m.seq)
                                if m.get_type() == "MISSION_ITEM_REACHED" else None)
        start_mission(link, vehicle.sysid, timeout_s=1.0, retries=3)
        deadline = time.monotonic() + 30
        while len([s for s in reached if s != 1]) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        link.unsubscribe(handle)
        hb = link.heartbeat(vehicle.sysid)
        assert hb.armed and hb.custom_mode == 10                      # AUTO
        # Rover reports do-items reached too (the DO_CHANGE_SPEED at 1), whether before the start
        # or not depends on where the mission stood; the waypoints: the start, then the first corner
        assert [seq for seq in reached if seq != 1][:2] == [2, 3], reached
        clear_refused = False
        try:
            clear_mission(link, vehicle.sysid, timeout_s=1.0, retries=1)
        except Exception:                                             # MAV_MISSION_ERROR while it runs
            clear_refused = True
        assert clear_refused


def test_mtusp_upload_start_and_download_cli(vehicle, tmp_path, capsys):
    with MavLink(vehicle.url) as link:
        link.wait_heartbeat(vehicle.sysid, 5.0)
        lat, lon = _here(link, vehicle.sysid)
    plan = {"vehicles": [{"id": "ugv1", "waypoints": [[0.0, 0.0], [12.0, 0.0], [12.0, 12.0]], "surveillance": [1]}],
            "sensor_range": 10.0, "alpha": 1.0, "objective": {"makespan": 24.0, "total": 24.0},
            "stats": {"sets": 1, "seconds": 0.0, "iterations": 0, "seed": 1},
            "vehicle": {"steering": "car", "turn_radius_m": 1.0}}   # SITL MODEL=rover is a car
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))
    url = f"{vehicle.url}#{vehicle.sysid}"
    rc = main(["upload", str(path), "--origin", f"{lat:.7f},{lon:.7f},28", "--vehicle", f"ugv1={url}",
               "--timeout", "1.0", "--heartbeat-timeout", "5", "--dwell", "1", "--start", "--keep-params"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    assert "ugv1 (system 1): 4 items uploaded, verified, started" in out.out, out.out
    back = tmp_path / "back.waypoints"
    rc = main(["download", "--vehicle", f"ugv1={url}", "--out", str(back), "--format", "wpl", "--timeout", "1.0"])
    assert rc == 0, capsys.readouterr().err
    got = read_wpl(back)
    assert [i.command for i in got.items] == [16, 16, 16, 16]
    assert [i.param1 for i in got.items[1:]] == [0.0, 1.0, 0.0]          # the dwell at the surveillance point
    assert abs(got.items[1].x * 1e-7 - lat) < 1e-6 and abs(got.items[1].y * 1e-7 - lon) < 1e-6


def test_mavsdk_reads_back_what_mission_io_uploaded(vehicle, run_async):
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    with MavLink(vehicle.url) as link:
        link.wait_heartbeat(vehicle.sysid, 5.0)
        mission = _square(*_here(link, vehicle.sysid), 8.0)
        upload_mission(link, vehicle.sysid, mission, **STEP)

    async def read_back():
        async with _mavsdk_system(vehicle) as system:
            return await MissionRawAsync(system).download_mission()

    items = run_async(read_back(), timeout=60)
    ours = mission.items
    assert len(items) == len(ours)
    for a, b in zip(ours[1:], items[1:]):                     # seq 0 is the vehicle's home
        assert (b.seq, b.command, b.x, b.y) == (a.seq, a.command, a.x, a.y)
        assert b.frame == {6: 3, 2: 0}.get(a.frame, a.frame)    # *_INT frames read back plain
        assert (b.param1, b.param2, b.param3) == (a.param1, a.param2, a.param3)


def test_mission_io_reads_back_what_mavsdk_uploaded(vehicle, run_async):
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
    from mavsdk.plugins.mission_raw import MissionItem

    with MavLink(vehicle.url) as link:
        link.wait_heartbeat(vehicle.sysid, 5.0)
        lat, lon = _here(link, vehicle.sysid)
    items = [MissionItem(i, 6, 16, int(i == 0), 1, float(i % 3), 0.0, 0.0, 0.0,
                         int(round((lat + i * 3e-5) * 1e7)), int(round(lon * 1e7)), 0.0, 0) for i in range(12)]

    async def upload():
        async with _mavsdk_system(vehicle) as system:
            await MissionRawAsync(system).upload_mission(items)

    run_async(upload(), timeout=60)
    with MavLink(vehicle.url) as link:
        link.wait_heartbeat(vehicle.sysid, 5.0)
        back = download_mission(link, vehicle.sysid, timeout_s=1.0, retries=3)
    assert len(back.items) == len(items)
    for ours, got in zip(items[1:], back.items[1:]):           # seq 0 is the vehicle's home
        assert (got.seq, got.frame, got.command, got.x, got.y) == (ours.seq, 3, 16, ours.x, ours.y)
        assert got.param1 == ours.param1                      # the hold time, whole seconds


def test_pause_holds_a_driving_rover_and_resume_drives_on_to_the_same_item(vehicle):
    from mission_io.pause import HoldMethod, pause_vehicle, resume_vehicle
    from mission_io.streams import MSG_GLOBAL_POSITION_INT, request_rates

    with MavLink(vehicle.url) as link:
        link.wait_heartbeat(vehicle.sysid, 5.0)
        request_rates(link, vehicle.sysid, {MSG_GLOBAL_POSITION_INT: 4.0})
        seen: list = []
        handle = link.subscribe(vehicle.sysid, lambda m: seen.append((time.monotonic(), m))
                                if m.get_type() in ("GLOBAL_POSITION_INT", "MISSION_CURRENT") else None)

        def last(kind, after, cond=lambda m: True, timeout=20.0):
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                got = [m for t, m in list(seen) if t > after and m.get_type() == kind and cond(m)]
                if got:
                    return got[-1]
                time.sleep(0.05)
            raise AssertionError(f"no {kind} after the step")

        moving = lambda m: math.hypot(m.vx, m.vy) > 100                          # noqa: E731
        try:
            upload_mission(link, vehicle.sysid, _square(*_here(link, vehicle.sysid), 40.0), **STEP)
            start_mission(link, vehicle.sysid, timeout_s=1.0, retries=3)
            last("GLOBAL_POSITION_INT", time.monotonic(), moving)
            item = last("MISSION_CURRENT", time.monotonic()).seq
            method = pause_vehicle(link, vehicle.sysid, **STEP)
            assert method == HoldMethod.MODE                 # Rover 4.7 refuses DO_PAUSE_CONTINUE
            t = time.monotonic()
            last("GLOBAL_POSITION_INT", t, lambda m: math.hypot(m.vx, m.vy) < 5)
            deadline = time.monotonic() + 5.0                 # HEARTBEAT at 1 Hz: the next one says HOLD
            while link.heartbeat(vehicle.sysid).custom_mode != 4 and time.monotonic() < deadline:
                time.sleep(0.05)
            assert link.heartbeat(vehicle.sysid).custom_mode == 4 and link.heartbeat(vehicle.sysid).armed
            resume_vehicle(link, vehicle.sysid, method, **STEP)
            t = time.monotonic()
            last("GLOBAL_POSITION_INT", t, moving)
            assert last("MISSION_CURRENT", t).seq == item    # not started again from item 1
        finally:
            link.unsubscribe(handle)
