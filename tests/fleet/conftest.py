"""Fixtures of the fleet tests: a vehicle bridge run in this process (fleet.vehiclebridge) between a mock
rover and a Zenoh session of the test, both over loopback."""

from __future__ import annotations

import threading

import pytest


@pytest.fixture
def inproc_bridge():
    """``(session, bridge, rover)``: a running :class:`fleet.vehiclebridge.VehicleBridge` for vehicle ugv4
    (system 4, ArduPilot) and the test's Zenoh session it connects to; stopped afterwards."""
    from fleet.bridgeconfig import BridgeConfig
    from fleet.mock import MockFleet, RoverSpec
    from fleet.vehiclebridge import VehicleBridge
    from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session

    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    with MockFleet.spawn([RoverSpec(sysid=4, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        rover = fleet.rovers[0]
        cfg = BridgeConfig("ugv4", rover.url, 4, 47.0, 8.0, zenoh=ZenohSettings(connect=(endpoint,)),
                           forward_mavlink=False)
        bridge = VehicleBridge(cfg)
        ready = threading.Event()
        thread = threading.Thread(target=bridge.run, args=(ready,), name="test-bridge", daemon=True)
        thread.start()
        try:
            assert ready.wait(15), "the bridge did not come up"
            yield session, bridge, rover
        finally:
            bridge.stop()
            thread.join(20)
            session.close()
