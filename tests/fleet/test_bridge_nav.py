"""The bridge sets the plans' navigation settings before uploading, refuses a plan the rover
cannot drive, and holds a driving rover for a replacement mission (bridge process, mock rover,
real Zenoh session over loopback)."""

import threading
import time

import pytest

from fleet import keys
from fleet.bridge import BridgeConfig
from fleet.records import Assignment, AssignmentReply
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from mission_io.geodesy import GeoFrame
from mission_io.link import MavLink
from mission_io.params import VehicleParams
from fleet.bridgeproc import BridgeProcess
from mtusp.vehicle import VehicleModel

FRAME = GeoFrame(47.397742, 8.545594, 488.0)
HOME_XY = (3.5, 2.5)
SKID = VehicleModel(steering="skid", clearance_m=0.3, speed_m_s=1.5)
FAST = dict(timeout_s=0.3, retries=3)


def _assign(session, a: Assignment) -> AssignmentReply:
    replies = list(session.get(keys.mission(a.vehicle), payload=a.to_json(), timeout=15.0))
    assert len(replies) == 1 and replies[0].ok is not None
    return AssignmentReply.from_json(replies[0].ok.payload.to_bytes())


@pytest.fixture
def rig(tmp_path):
    from fleet.mock import MockFleet, RoverSpec

    lat, lon, alt = FRAME.to_wgs84(*HOME_XY)
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    specs = [RoverSpec(sysid=s, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, upload_item_interval_ms=20.0)
             for s in (7, 8)]
    with MockFleet.spawn(specs) as fleet:
        bridges = []
        try:
            for rover, vid in zip(fleet.rovers, ("ugv7", "ugv8")):
                # whole missions: the replacement below must go up in HOLD from its first item to its last
                cfg = BridgeConfig(vid, rover.url, rover.sysid, FRAME.lat_deg, FRAME.lon_deg, FRAME.alt_m,
                                   zenoh=ZenohSettings(connect=(endpoint,)), vehicle_model=SKID, first_window=False)
                bridges.append(BridgeProcess.spawn(cfg, tmp_path / f"{vid}.log"))
            yield session, fleet.rovers
        finally:
            for b in bridges:
                b.close()
            session.close()


def _wait_alive(session, vehicle: str, timeout: float = 15.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if list(session.liveliness().get(keys.alive(vehicle), timeout=1.0)):
            return
        time.sleep(0.1)
    raise AssertionError(f"{vehicle} never came alive")


def test_bridge_sets_params_refuses_car_rover_and_holds_for_a_replacement(rig):
    session, rovers = rig
    with MavLink(rovers[1].url, source_system=253) as link:  # make ugv8 a car-like rover
        link.wait_heartbeat(8, timeout=5)
        car = VehicleParams(link, 8, **FAST)
        car.set("SERVO1_FUNCTION", 26)
        car.set("SERVO3_FUNCTION", 70)
        speed8 = car.get("WP_SPEED")
    _wait_alive(session, "ugv7")
    _wait_alive(session, "ugv8")

    far = [HOME_XY, (40.0, 2.5), (40.0, 40.0), (3.5, 40.0)]
    reply = _assign(session, Assignment.of_route("ugv7", 1, far, reason="initial"))
    assert reply.ok and reply.started
    refused = _assign(session, Assignment.of_route("ugv8", 1, far, reason="initial"))
    assert not refused.ok
    assert ("vehicle ugv8 is a car-like rover (SERVO1_FUNCTION 26, SERVO3_FUNCTION 70) but the plan needs skid "
            "steering") in refused.error

    with MavLink(rovers[0].url, source_system=252) as link:
        link.wait_heartbeat(7, timeout=5)
        p = VehicleParams(link, 7, **FAST)
        assert p.get("WP_SPEED") == 1.5 and p.get("WP_RADIUS") == pytest.approx(0.3)
        assert p.get("WP_PIVOT_ANGLE") == 30
        # the rover drives in AUTO; a replacement assignment must hold it while its mission goes up
        modes, current, lock = [], [], threading.Lock()

        def on(msg):
            with lock:
                if msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1:
                    modes.append((time.monotonic(), msg.custom_mode, bool(msg.base_mode & 128)))
                elif msg.get_type() == "MISSION_CURRENT":
                    current.append((time.monotonic(), msg.seq))
        link.subscribe(7, on)
        deadline = time.monotonic() + 10
        while not (modes and modes[-1][1] == 10 and modes[-1][2]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert modes and modes[-1][1] == 10, modes
        long = [HOME_XY] + [(3.5 + 0.5 * (i % 2), 2.5 + 0.3 * i) for i in range(1, 90)]
        t0 = time.monotonic()
        reply = _assign(session, Assignment.of_route("ugv7", 2, long, reason="dropout", start=False))
        t1 = time.monotonic()
        assert reply.ok and reply.started  # held for the upload, so started again although start=False
        time.sleep(1.5)
        with lock:
            during = [m for t, m, _ in modes if t0 + 0.1 < t < t1 - 0.3]  # inside the upload (~2 s)
            after = [seq for t, seq in current if t > t0]  # reported on each change
        assert during and set(during) == {4}, during
        assert 1 in after and after[-1] in (1, 2), after  # set to item 1, driving towards it (or just past)
    with MavLink(rovers[1].url, source_system=251) as link:
        link.wait_heartbeat(8, timeout=5)
        assert VehicleParams(link, 8, **FAST).get("WP_SPEED") == speed8  # the refused rover kept its settings
