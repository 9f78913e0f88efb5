"""MAVSDK (an implementation nobody here wrote) against the mock rover, unmodified."""

from __future__ import annotations

import asyncio
import json
import time

import pytest

from fleet.mock import MockFleet, RoverSpec

import mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync  # noqa: E402
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem  # noqa: E402

LAT, LON = 47.3977, 8.5456
INT_FRAME_AS_PLAIN = {5: 0, 6: 3, 11: 10}


def _mission(n: int, lat0: float = LAT, lon0: float = LON, hold_every: int = 7) -> list:
    """n waypoints 1.1 m apart northwards, relative-altitude INT frame, some with a hold time."""
    return [MissionItem(i, 6, 16, 1 if i == 0 else 0, 1, float(2 if i % hold_every == 3 else 0), 0.0, 0.0, 0.0,
                        int(round((lat0 + i * 1e-5) * 1e7)), int(round(lon0 * 1e7)), 0.0, 0)
            for i in range(n)]


def _expected_readback(items: list, flavour: str, home: tuple[int, int, float]) -> list[tuple]:
    """What the vehicle returns: ArduPilot turns item 0 into home and *_INT frames into plain ones."""
    out = []
    for it in items:
        frame, x, y, z = it.frame, it.x, it.y, it.z
        if flavour == "ardupilot":
            frame = INT_FRAME_AS_PLAIN.get(frame, frame)
            if it.seq == 0:
                frame, x, y, z = 0, home[0], home[1], home[2]
        out.append((it.seq, frame, it.command, it.param1, it.param2, it.param3, it.param4, x, y, z))
    return out


async def _first(stream):
    """The next value of a MAVSDK subscription (its cached getters start as NaN/False)."""
    async for value in stream:
        return value


def _as_tuples(items: list) -> list[tuple]:
    return [(i.seq, i.frame, i.command, i.param1, i.param2, i.param3, i.param4, i.x, i.y, i.z) for i in items]


@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_mavsdk_upload_100_download_identical_arm_auto_start_reached(flavour, mavsdk_kit, run_async):
    spec = RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, home_alt_m=488.0, flavour=flavour,
                     time_scale=10.0, speed_m_s=2.0, acceptance_radius_m=0.5)
    items = _mission(100)

    async def scenario(url):
        async with mavsdk_kit.session(url) as m:
            system = (await mavsdk_kit.systems(m, [1]))[1]
            deadline = time.monotonic() + 3  # MAVSDK settles the vehicle type a moment after discovery
            while await system.vehicle_type() != mavsdk.Vehicle.ROVER and time.monotonic() < deadline:
                await asyncio.sleep(0.05)
            assert await system.vehicle_type() == mavsdk.Vehicle.ROVER
            assert await system.autopilot_type() == (mavsdk.Autopilot.ARDUPILOT if flavour == "ardupilot"
                                                      else mavsdk.Autopilot.PX4)
            raw = MissionRawAsync(system)
            await raw.upload_mission(items)
            back = await raw.download_mission()
            home = (int(round(LAT * 1e7)), int(round(LON * 1e7)), 488.0)
            assert _as_tuples(back) == _expected_readback(items, flavour, home)
            reached: list[int] = []
            direct = MavlinkDirectAsync(system)

            async def watch():
                async for msg in direct.subscribe_message("MISSION_ITEM_REACHED"):
                    reached.append(json.loads(msg.fields_json)["seq"])

            watcher = asyncio.create_task(watch())
            telemetry = TelemetryAsync(system)
            start = await _first(telemetry.subscribe_position())
            await ActionAsync(system).arm()
            await raw.start_mission()
            deadline = time.monotonic() + 15
            while len(reached) < 3 and time.monotonic() < deadline:
                await asyncio.sleep(0.1)
            now = await _first(telemetry.subscribe_position())
            watcher.cancel()
            assert reached[:3] == ([1, 2, 3] if flavour == "ardupilot" else [0, 1, 2])
            moved_m = (now.latitude_deg - start.latitude_deg) * 111_195
            assert moved_m > 1.0, f"rover moved {moved_m:.2f} m north"
            assert await _first(telemetry.subscribe_armed())
            progress = await _first(raw.subscribe_mission_progress())
            assert progress.total == 100 and progress.current >= 3

    with MockFleet.spawn([spec]) as fleet:
        run_async(scenario(fleet.rovers[0].mavsdk_url), timeout=60)


def test_three_rovers_one_port_one_mavsdk_each_keeps_its_own_mission(mavsdk_kit, run_async):
    specs = [RoverSpec(sysid=s, home_lat_deg=LAT, home_lon_deg=LON + 1e-4 * s) for s in (1, 2, 3)]
    missions = {s: _mission(5 + 3 * s, lat0=LAT + s * 1e-3) for s in (1, 2, 3)}

    async def scenario(url):
        async with mavsdk_kit.session(url) as m:
            systems = await mavsdk_kit.systems(m, [1, 2, 3])
            for s, system in systems.items():
                await MissionRawAsync(system).upload_mission(missions[s])
            for s, system in systems.items():
                back = await MissionRawAsync(system).download_mission()
                home = (int(round(LAT * 1e7)), int(round((LON + 1e-4 * s) * 1e7)), 0.0)
                assert _as_tuples(back) == _expected_readback(missions[s], "ardupilot", home), f"sysid {s}"

    with MockFleet.spawn(specs, shared_port=True) as fleet:
        assert len({r.port for r in fleet.rovers}) == 1
        assert len({r.pid for r in fleet.rovers}) == 1
        run_async(scenario(fleet.rovers[0].mavsdk_url), timeout=60)


def test_mavsdk_over_tcp(mavsdk_kit, run_async):
    async def scenario(url):
        async with mavsdk_kit.session(url) as m:
            system = (await mavsdk_kit.systems(m, [9]))[9]
            raw = MissionRawAsync(system)
            await raw.upload_mission(_mission(10))
            assert len(await raw.download_mission()) == 10

    with MockFleet.spawn([RoverSpec(sysid=9, home_lat_deg=LAT, home_lon_deg=LON)], transport="tcp") as fleet:
        assert fleet.rovers[0].mavsdk_url.startswith("tcpout://")
        run_async(scenario(fleet.rovers[0].mavsdk_url), timeout=60)


def test_mavsdk_over_a_serial_line(mavsdk_kit, run_async):
    """The mock on a pseudo-terminal, MAVSDK on its other end with MAVSDK's own spelling
    ``serial:///dev/pts/N:57600``: upload and read back."""
    async def scenario(url):
        async with mavsdk_kit.session(url) as m:
            system = (await mavsdk_kit.systems(m, [9], timeout=20))[9]
            raw = MissionRawAsync(system)
            await raw.upload_mission(_mission(10))
            assert len(await raw.download_mission()) == 10

    with MockFleet.spawn([RoverSpec(sysid=9, home_lat_deg=LAT, home_lon_deg=LON)], transport="serial") as fleet:
        rover = fleet.rovers[0]
        assert rover.device.startswith("/dev/") and rover.mavsdk_url == f"serial://{rover.device}:57600"
        run_async(scenario(rover.mavsdk_url), timeout=60)
