"""Fixtures of the fleet tests: a vehicle bridge run in this process (fleet.vehiclebridge) between a mock
rover and a Zenoh session of the test, both over loopback."""

from __future__ import annotations

import contextlib
import threading

import pytest


@contextlib.contextmanager
def _running(cfg):
    """A :class:`fleet.vehiclebridge.VehicleBridge` of ``cfg`` running on a thread, up; stopped afterwards."""
    from fleet.vehiclebridge import VehicleBridge

    bridge = VehicleBridge(cfg)
    ready = threading.Event()
    thread = threading.Thread(target=bridge.run, args=(ready,), name="test-bridge", daemon=True)
    thread.start()
    try:
        assert ready.wait(15), "the bridge did not come up"
        yield bridge
    finally:
        bridge.stop()
        thread.join(20)


@pytest.fixture
def bridge_running():
    """``bridge_running(cfg)``: a context manager that runs a bridge of ``cfg`` in this process."""
    return _running


@pytest.fixture
def inproc_bridge():
    """``(session, bridge, rover)``: a running :class:`fleet.vehiclebridge.VehicleBridge` for vehicle ugv4
    (system 4, ArduPilot) and the test's Zenoh session it connects to; stopped afterwards."""
    from fleet.bridgeconfig import BridgeConfig
    from fleet.mock import MockFleet, RoverSpec
    from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session

    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    with MockFleet.spawn([RoverSpec(sysid=4, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        rover = fleet.rovers[0]
        cfg = BridgeConfig("ugv4", rover.url, 4, 47.0, 8.0, zenoh=ZenohSettings(connect=(endpoint,)),
                           forward_mavlink=False)
        try:
            with _running(cfg) as bridge:
                yield session, bridge, rover
        finally:
            session.close()
