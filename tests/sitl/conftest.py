"""Fixtures for tests that run on ArduPilot Rover SITL, or on it and the mock rover alike.

- ``sitl`` (session): SITL instance 0 started, booted and EKF-ready; skipped with the reason
  when no SITL is found (see :mod:`tests.sitl.harness`). Stopped by process group at the end.
- ``mock_rover`` (session): a mock rover (TCP, same home, time scale = the SITL's SPEEDUP).
- ``vehicle``: parametrised over ``["mock", "sitl"]``: one test body, every implementation. Each
  test gets the vehicle disarmed, in MANUAL, with no mission, its streams at their default rates.
- ``gcs``: a :class:`tests.sitl.gcs.Gcs` on ``vehicle``, closed after the test.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import pytest

os.environ.setdefault("MAVLINK20", "1")

from tests.sitl.gcs import Gcs  # noqa: E402
from tests.sitl.harness import DEFAULT_HOME, DEFAULT_SPEEDUP, running_sitl, skip_reason  # noqa: E402

SITL_INSTANCE = 0
SPEEDUP = float(os.environ.get("MTUSP_SITL_SPEEDUP", DEFAULT_SPEEDUP))
HOME = DEFAULT_HOME[:2]
FORCE = 21196      # MAV_CMD_COMPONENT_ARM_DISARM param2: force


@dataclass(frozen=True)
class Vehicle:
    """One implementation under test."""

    kind: str                 # "mock" or "sitl"
    url: str                  # pymavlink / mission_io URL (TCP)
    mavsdk_url: str           # another port where the vehicle has one (SITL SERIAL1)
    sysid: int
    protocol_scale: float
    """The vehicle's seconds per wall second for protocol timers and stream rates (SITL: its
    SPEEDUP; the mock's protocol runs on the wall clock)."""
    home: tuple[float, float]

    def wall_s(self, vehicle_s: float) -> float:
        """Wall seconds that ``vehicle_s`` of the vehicle's protocol time take."""
        return vehicle_s / self.protocol_scale


@pytest.fixture(scope="session")
def sitl():
    reason = skip_reason()
    if reason is not None:
        pytest.skip(reason)
    with running_sitl(SITL_INSTANCE, speedup=SPEEDUP) as instance:
        yield instance


@pytest.fixture(scope="session")
def mock_rover():
    from fleet.mock import MockFleet, RoverSpec

    spec = RoverSpec(sysid=1, home_lat_deg=HOME[0], home_lon_deg=HOME[1], home_alt_m=DEFAULT_HOME[2],
                     time_scale=SPEEDUP, upload_item_interval_ms=2.0)
    with MockFleet.spawn([spec], transport="tcp") as fleet:
        yield fleet.rovers[0]


# the messages tests and mission_io ask for by SET_MESSAGE_INTERVAL (mission_io.position.read_fix:
# GPS_RAW_INT, GLOBAL_POSITION_INT, EKF_STATUS_REPORT); SYS_STATUS, MISSION_CURRENT for good measure
_RATED = (1, 24, 33, 42, 193)
_ALL_STREAMS = 0


def _default_rates(g: Gcs) -> None:
    """Every stream group at its fresh-link 1 Hz and no message's own interval: the vehicle is one
    per session, and a test that asked for 4 Hz (or failed before putting it back) must not leave
    it to the next. The interval commands are answered after the stream request is handled (one
    link, in order), so their acknowledgements mean both are in effect."""
    g.mav.request_data_stream_send(g.target, 1, _ALL_STREAMS, 1, 1)
    for msg_id in _RATED:
        g.result(511, msg_id, 0)   # interval 0: back to its group's rate


def reset(v: Vehicle) -> None:
    """Disarmed, MANUAL, no mission, default stream rates (what every test starts from)."""
    g = Gcs(v.url, v.sysid)
    try:
        g.command(400, 0, FORCE)
        g.set_mode(0)
        assert g.clear() == 0, f"{v.kind}: MISSION_CLEAR_ALL refused"
        _default_rates(g)
    finally:
        g.close()


@pytest.fixture(params=["mock", "sitl"])
def vehicle(request) -> Vehicle:
    if request.param == "sitl":
        s = request.getfixturevalue("sitl")
        v = Vehicle("sitl", s.url, s.mavsdk_url, s.sysid, s.speedup, HOME)
    else:
        r = request.getfixturevalue("mock_rover")
        v = Vehicle("mock", r.url, r.mavsdk_url, r.sysid, 1.0, HOME)
    reset(v)
    return v


@pytest.fixture
def gcs(vehicle):
    g = Gcs(vehicle.url, vehicle.sysid)
    try:
        yield g
    finally:
        g.close()


@pytest.fixture
def run_async():
    """``run_async(coro, timeout)``: run a coroutine (MAVSDK) to completion, bounded."""
    import asyncio

    def run(coro, timeout: float = 60.0):
        return asyncio.run(asyncio.wait_for(coro, timeout))
    return run
