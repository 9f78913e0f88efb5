"""Helpers for the mock rover tests: a small pymavlink ground station, one ArduPilot and one PX4 rover, and
a MAVSDK session."""

from __future__ import annotations

import asyncio
import contextlib
import os
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

GCS_SYSID = 245


class Gcs:
    """A pymavlink ground station on one rover's URL; every wait is bounded."""

    def __init__(self, url: str, key: bytes | None = None, sysid: int = GCS_SYSID) -> None:
        self.conn = mavutil.mavlink_connection(url, source_system=sysid, source_component=190,
                                               dialect="ardupilotmega")
        if key is not None:
            self.conn.setup_signing(key, sign_outgoing=True)
        self.mav = self.conn.mav
        self.heartbeat()

    def heartbeat(self) -> None:
        self.mav.heartbeat_send(6, 8, 0, 0, 0)  # GCS, INVALID autopilot

    def recv(self, types, timeout: float = 3.0, cond=None, sysid: int | None = None):
        """The next message of ``types`` (from ``sysid``) satisfying ``cond``, or None after ``timeout``."""
        deadline = time.monotonic() + timeout
        types = [types] if isinstance(types, str) else list(types)
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.conn.recv_match(type=types, blocking=True, timeout=min(left, 0.2))
            if msg is None:
                continue
            if sysid is not None and msg.get_srcSystem() != sysid:
                continue
            if cond is None or cond(msg):
                return msg

    def collect(self, types, seconds: float, sysid: int | None = None) -> list:
        out, deadline = [], time.monotonic() + seconds
        while time.monotonic() < deadline:
            msg = self.recv(types, timeout=deadline - time.monotonic(), sysid=sysid)
            if msg is not None:
                out.append(msg)
        return out

    def drain(self) -> None:
        while self.conn.recv_match(blocking=False) is not None:
            pass

    def command(self, target: int, command: int, *params: float, timeout: float = 3.0):
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(target, 1, command, 0, *p)
        return self.recv("COMMAND_ACK", timeout, cond=lambda m: m.command == command, sysid=target)

    def upload(self, target: int, items: list, timeout: float = 5.0) -> tuple[int | None, list[str]]:
        """Answer every request with its item; (MISSION_ACK type or None on timeout, request types seen)."""
        self.mav.mission_count_send(target, 1, len(items), 0)
        kinds: list[str] = []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            msg = self.recv(["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"],
                            deadline - time.monotonic(), sysid=target)
            if msg is None:
                break
            if msg.get_type() == "MISSION_ACK":
                return msg.type, kinds
            kinds.append(msg.get_type())
            self.mav.send(items[msg.seq])
        return None, kinds

    def download(self, target: int, timeout: float = 5.0) -> list | None:
        self.mav.mission_request_list_send(target, 1, 0)
        count = self.recv("MISSION_COUNT", timeout, sysid=target)
        if count is None:
            return None
        out = []
        for seq in range(count.count):
            self.mav.mission_request_int_send(target, 1, seq, 0)
            item = self.recv("MISSION_ITEM_INT", timeout, cond=lambda m, s=seq: m.seq == s, sysid=target)
            if item is None:
                return None
            out.append(item)
        self.mav.mission_ack_send(target, 1, 0, 0)
        return out

    def item(self, target: int, seq: int, lat_deg: float, lon_deg: float, *, frame: int = 6, command: int = 16,
             current: int = 0, params=(0.0, 0.0, 0.0, 0.0), z: float = 0.0):
        return self.mav.mission_item_int_encode(target, 1, seq, frame, command, current, 1, *params,
                                                int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)), z, 0)

    def fast_streams(self, sysid: int = 1) -> None:
        """ATTITUDE and LOCAL_POSITION_NED every 20 ms (wall)."""
        for msg_id in (30, 32):
            assert self.command(sysid, 511, msg_id, 20_000).result == 0

    def start_mission(self, lat: float, lon: float, points_ne, sysid: int = 1) -> None:
        """Upload home at (lat, lon) and a waypoint at each (north, east) metres from it, arm, AUTO."""
        items = [self.item(sysid, 0, lat, lon, current=1)]
        items += [self.item(sysid, i + 1, lat + n / 111_319.5, lon + e / 75_300.0) for i, (n, e) in enumerate(points_ne)]
        assert self.upload(sysid, items)[0] == 0
        assert self.command(sysid, 400, 1).result == 0
        assert self.command(sysid, 176, 1, 10).result == 0       # AUTO

    def close(self) -> None:
        self.conn.close()


@pytest.fixture
def gcs():
    """``gcs(url, key=None)`` opens a ground station; all are closed after the test."""
    opened: list[Gcs] = []

    def open_(url: str, key: bytes | None = None, sysid: int = GCS_SYSID) -> Gcs:
        g = Gcs(url, key, sysid)
        opened.append(g)
        return g

    try:
        yield open_
    finally:
        for g in opened:
            g.close()


class Bench:
    """One :class:`~fleet.mock.vehicle.Rover` in this process, on simulated time: messages a ground station
    encodes (pymavlink) go to ``commands.handle``, and what the rover sends is parsed back."""

    def __init__(self, **spec) -> None:
        import io

        from pymavlink.dialects.v20 import ardupilotmega as mavlink

        from fleet.mock.spec import RoverSpec
        from fleet.mock.vehicle import Rover

        self._out = io.BytesIO()
        self.rover = Rover(RoverSpec(**{"sysid": 1, "home_lat_deg": 47.3977, "home_lon_deg": 8.5456, **spec}),
                           mavlink.MAVLink(self._out, spec.get("sysid", 1), 1), start_s=0.0)
        self.gcs = mavlink.MAVLink(None, GCS_SYSID, 190)
        self._parser = mavlink.MAVLink(None, GCS_SYSID, 190)
        self.now_s = 0.0

    def handle(self, msg) -> list:
        """Hand the rover one message (encoded and parsed as on a link); what it sent back."""
        from fleet.mock import commands

        parsed = self._parser.parse_buffer(msg.pack(self.gcs))[0]
        self.rover.step(self.now_s)
        commands.handle(self.rover, parsed, self.now_s)
        self.rover.flush_texts()
        return self.sent()

    def command(self, command: int, *params: float):
        """A COMMAND_LONG; its COMMAND_ACK (and, after it, anything else sent: ``.after``)."""
        p = list(params) + [0.0] * (7 - len(params))
        out = self.handle(self.gcs.command_long_encode(self.rover.spec.sysid, 1, command, 0, *p))
        acks = [i for i, m in enumerate(out) if m.get_type() == "COMMAND_ACK"]
        ack = out[acks[0]]
        ack.after = out[acks[0] + 1:]
        return ack

    def advance(self, seconds: float) -> list:
        """Run the rover for ``seconds`` of simulated time, serviced as its process would; what it sent."""
        end = self.now_s + seconds
        while self.now_s < end - 1e-9:
            self.now_s = min(end, self.now_s + 0.05)
            self.rover.service(self.now_s)
        return self.sent()

    def sent(self) -> list:
        data = self._out.getvalue()
        self._out.seek(0)
        self._out.truncate()
        return self._parser.parse_buffer(data) or []


@pytest.fixture
def bench():
    """``bench(**spec)``: a :class:`Bench` rover (sysid 1 at SITL's default home unless told otherwise)."""
    return Bench


# One home for the rovers of the wire tests (ArduPilot SITL's default location, an odd altitude).
WIRE_HOME = dict(home_lat_deg=47.3977, home_lon_deg=8.5456, home_alt_m=488.25)


@pytest.fixture(scope="module")
def ardupilot():
    """One ArduPilot mock rover (sysid 1) over UDP, shared by a test module."""
    from fleet.mock import MockFleet, RoverSpec

    with MockFleet.spawn([RoverSpec(sysid=1, **WIRE_HOME)]) as fleet:
        yield fleet.rovers[0]


@pytest.fixture
def px4(gcs):
    """A ground station on a PX4 mock rover (sysid 3) over TCP."""
    from fleet.mock import MockFleet, RoverSpec

    with MockFleet.spawn([RoverSpec(sysid=3, flavour="px4", **WIRE_HOME)], transport="tcp") as fleet:
        yield gcs(fleet.rovers[0].url)


@contextlib.asynccontextmanager
async def mavsdk_session(url: str):
    """A MAVSDK ground station connected to ``url``."""
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk

    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        yield mavsdk


async def systems_by_id(mavsdk, sysids, timeout: float = 10.0) -> dict:
    """Wait until MAVSDK saw a heartbeat from every system id in ``sysids``; {sysid: System}."""
    deadline = time.monotonic() + timeout
    while True:
        found = {await s.get_system_id(): s for s in await mavsdk.get_systems()}
        # connected = MAVSDK "discovered" the autopilot; before that its mission client does not
        # know the autopilot type yet and refuses ArduPilot's float MISSION_REQUEST.
        ready = [i for i in sysids if i in found and await found[i].is_connected()
                 and (await found[i].autopilot_type()).name != "UNKNOWN"]
        if len(ready) == len(sysids):
            return {i: found[i] for i in sysids}
        if time.monotonic() > deadline:
            raise TimeoutError(f"MAVSDK saw systems {sorted(found)}, wanted {sorted(sysids)}")
        await asyncio.sleep(0.1)


@pytest.fixture
def run_async():
    def run(coro, timeout: float = 60.0):
        return asyncio.run(asyncio.wait_for(coro, timeout))
    return run


@pytest.fixture
def mavsdk_kit():
    """``.session(url)`` (async context manager) and ``.systems(mavsdk, sysids)``."""
    import types

    return types.SimpleNamespace(session=mavsdk_session, systems=systems_by_id)
