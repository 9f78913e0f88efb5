"""Fixtures for mission_io tests: MAVSDK as an independent vehicle / GCS over UDP loopback."""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")

DATA = Path(__file__).resolve().parents[1] / "data"


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="session")
def _quiet_mavsdk():
    """MAVSDK's C++ log goes to stdout by default; route it to nowhere during tests."""
    import mavsdk

    mavsdk.log_subscribe(lambda level, message, file, line: True)
    yield
    mavsdk.log_unsubscribe()


@pytest.fixture
def udp_port():
    """A function returning a free UDP port on 127.0.0.1."""
    return free_udp_port


@pytest.fixture
def small_plan():
    """tests/data/mission_plan_small.json as the typed plan document."""
    from mtusp.document import Plan

    return Plan.from_json(json.loads((DATA / "mission_plan_small.json").read_text()))


class MavsdkVehicle:
    """MAVSDK's vehicle side: an AUTOPILOT component with the mission_raw_server plugin."""

    def __init__(self) -> None:
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw_server import MissionRawServer

        self.port = free_udp_port()
        self.url = f"udpout:127.0.0.1:{self.port}"
        self.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        result = self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{self.port}")
        assert int(result) == 0, f"MAVSDK could not listen on {self.port}: {result}"
        self.server = MissionRawServer(self.mavsdk.server_component())
        self.incoming: list = []
        self.clears = 0
        self._cond = threading.Condition()
        self.server.subscribe_incoming_mission(self._on_mission)
        self.server.subscribe_clear_all(self._on_clear)

    def _on_mission(self, result, plan, _user) -> None:
        with self._cond:
            self.incoming.append((result, list(plan.mission_items)))
            self._cond.notify_all()

    def _on_clear(self, _data, _user) -> None:
        with self._cond:
            self.clears += 1
            self._cond.notify_all()

    def wait_missions(self, n: int, timeout: float = 3.0) -> list:
        deadline = time.monotonic() + timeout
        with self._cond:
            while len(self.incoming) < n and time.monotonic() < deadline:
                self._cond.wait(0.05)
            return list(self.incoming)

    def close(self) -> None:
        self.mavsdk.destroy()


@pytest.fixture(scope="module")
def mavsdk_vehicle(_quiet_mavsdk):
    vehicle = MavsdkVehicle()
    try:
        yield vehicle
    finally:
        vehicle.close()


@pytest.fixture(scope="module")
def mavsdk_link(mavsdk_vehicle):
    """Our MavLink to the MAVSDK vehicle, its heartbeat already seen (system 1)."""
    from mission_io.link import MavLink

    link = MavLink(mavsdk_vehicle.url)
    try:
        link.wait_heartbeat(1, timeout=5.0)
        yield link
    finally:
        link.close()


class MavsdkGcs:
    """MAVSDK's GCS side seeing a fake autopilot (our heartbeats), for MissionRaw's importers."""

    def __init__(self, autopilot: int) -> None:
        from mavsdk import ComponentType, Configuration, Mavsdk
        from mavsdk.plugins.mission_raw import MissionRaw
        from pymavlink import mavutil

        port = free_udp_port()
        self.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
        self._conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1,
                                                source_component=1, dialect="ardupilotmega")
        self._stop = threading.Event()

        def beat() -> None:
            while not self._stop.is_set():
                self._conn.mav.heartbeat_send(10, autopilot, 0, 0, 3)  # ground rover
                self._stop.wait(0.2)

        self._thread = threading.Thread(target=beat, daemon=True)
        self._thread.start()
        system = self.mavsdk.first_autopilot(5.0)
        assert system is not None, "MAVSDK did not see our fake autopilot"
        self.mission_raw = MissionRaw(system)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.mavsdk.destroy()
        self._conn.close()


@pytest.fixture(scope="module", params=["ardupilot", "px4"])
def mavsdk_gcs(request, _quiet_mavsdk):
    gcs = MavsdkGcs(3 if request.param == "ardupilot" else 12)
    try:
        yield request.param, gcs
    finally:
        gcs.close()
