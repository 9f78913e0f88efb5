"""``mtusp status``: the live view reads the fleet's real Zenoh keys (the table itself: tests/app/test_fleetview.py)."""

import re
import subprocess
import sys
import threading
import time

import pytest

from fleet import keys
from fleet.records import VehicleStatus
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from fleet.childenv import child_env
from mtusp.app.status import FleetView


def _status(vid: str, **kw) -> VehicleStatus:
    base = dict(vehicle=vid, sysid=1, time_ns=time.time_ns(), x_m=3.0, y_m=4.5, mode="AUTO", armed=True,
                battery_remaining_pct=87.0, mission_seq_current=5, waypoint_reached=3, plan_version=2,
                ground_speed_m_s=1.2, heartbeat_fresh=True)
    base.update(kw)
    return VehicleStatus(**base)


def test_status_once_against_a_publishing_session():
    """A real session publishes status and holds a liveliness token; the CLI in a child process sees both."""
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    stop = threading.Event()
    token = session.liveliness().declare_token(keys.alive("ugv7"))

    def publish() -> None:
        while not stop.is_set():
            session.put(keys.status("ugv7"), _status("ugv7", mode="HOLD", battery_remaining_pct=55.0).to_json())
            stop.wait(0.1)

    t = threading.Thread(target=publish, daemon=True)
    t.start()
    try:
        out = subprocess.run([sys.executable, "-m", "mtusp", "status", "--once", "--wait", "3",
                              "--zenoh-connect", endpoint], capture_output=True, text=True, timeout=60,
                             env=child_env())
    finally:
        stop.set()
        t.join()
        token.undeclare()
        session.close()
    assert out.returncode == 0, out.stderr
    row = next(line for line in out.stdout.splitlines() if line.startswith("ugv7"))
    assert "HOLD" in row and "55 %" in row and row.rstrip().endswith("up")


def test_status_once_with_nobody_there_exits_1():
    out = subprocess.run([sys.executable, "-m", "mtusp", "status", "--once", "--wait", "0.5",
                          "--zenoh-connect", loopback_endpoint()], capture_output=True, text=True, timeout=60,
                         env=child_env())
    assert out.returncode == 1
    assert "no vehicle heard yet" in out.stdout


@pytest.mark.parametrize("flag", ["--wait", "--interval", "--stale-after"])
def test_bad_durations_are_one_line_errors(flag):
    out = subprocess.run([sys.executable, "-m", "mtusp", "status", "--once", flag, "-1"], capture_output=True,
                         text=True, timeout=60, env=child_env())
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1 and flag in out.stderr


def test_a_late_viewer_gets_the_current_plan_from_the_coordinator_link():
    """The coordinator's link answers queries of the plan key: `mtusp status` started mid-run
    shows progress against the plan in force, not '-'."""
    from fleet.link import FleetLink
    from fleet.viewfeed import fetch_plan

    endpoint = loopback_endpoint()
    link = FleetLink(ZenohSettings(listen=(endpoint,)), on_status=lambda st, now: None,
                     on_alive=lambda v, present, now: None)
    link.open()
    viewer = None
    try:
        link.publish_plan(version=3, reason="dropout",
                          plan_json={"vehicles": [{"id": "ugv1", "waypoints": [[0, 0]] * 7}]})
        viewer = open_session(ZenohSettings(connect=(endpoint,)))
        view = FleetView()
        deadline = time.monotonic() + 20
        while view.plan_version is None:  # the query may go out before the link is routed: ask again
            assert time.monotonic() < deadline, "no plan from the coordinator's link"
            fetch_plan(viewer, view, timeout_s=1.0)
        assert view.plan_version == 3 and view.plan_lengths == {"ugv1": 7}
    finally:
        if viewer is not None:
            viewer.close()
        link.close()


def _status_once(endpoint: str, wait_s: float = 3.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mtusp", "status", "--once", "--wait", str(wait_s),
                           "--zenoh-connect", endpoint], capture_output=True, text=True, timeout=60,
                          env=child_env())


def _row(out: subprocess.CompletedProcess, vid: str) -> str:
    rows = [line for line in out.stdout.splitlines() if line.startswith(vid)]
    assert rows, f"no row for {vid}: {out.stdout}{out.stderr}"
    return rows[0]


def test_a_frozen_autopilot_behind_a_live_bridge_is_stale_and_gps_battery_are_shown(tmp_path):
    """The mock rover's process is SIGSTOPped, its bridge goes on publishing: the row says STALE
    autopilot with the heartbeat's age, not ok (the bridge's own age stays small)."""
    from fleet.bridge import BridgeConfig
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.geodesy import GeoFrame
    from fleet.bridgeproc import BridgeProcess

    frame = GeoFrame(47.397742, 8.545594, 488.0)
    lat, lon, alt = frame.to_wgs84(3.5, 2.5)
    endpoint = loopback_endpoint()
    session = open_session(ZenohSettings(listen=(endpoint,)))
    heard = threading.Event()
    sub = session.declare_subscriber(keys.status("ugv7"), lambda s: heard.set()
                                     if VehicleStatus.from_json(s.payload.to_bytes()).gps_fix_type else None)
    try:
        with MockFleet.spawn([RoverSpec(sysid=7, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt)]) as fleet:
            rover = fleet.rovers[0]
            cfg = BridgeConfig("ugv7", rover.url, 7, frame.lat_deg, frame.lon_deg, frame.alt_m,
                               zenoh=ZenohSettings(connect=(endpoint,), listen=("tcp/127.0.0.1:0",)))
            bridge = BridgeProcess.spawn(cfg, tmp_path / "bridge.log")  # listens: the viewer meets it by gossip
            try:
                assert heard.wait(30), "no status with a GPS fix from the bridge"
                healthy = _row(_status_once(endpoint, 2.5), "ugv7")
                assert " ok " in healthy and "RTK fixed 10 sat" in healthy and "12.6 V 100 %" in healthy, healthy
                rover.hang()
                try:
                    out = _status_once(endpoint, 4.0)
                finally:
                    rover.resume()
                assert bridge.alive()
            finally:
                bridge.close()
    finally:
        sub.undeclare()
        session.close()
    assert out.returncode == 0, out.stderr
    row = _row(out, "ugv7")
    assert "STALE autopilot" in row and " ok " not in row, row
    autopilot_age, bridge_age = (float(x.split()[-1]) for x in row.split(" s ago")[:2])
    assert autopilot_age > 2.0 and bridge_age < 1.5, row


def test_a_lost_rover_stays_listed_with_since_when_for_a_late_viewer():
    """The coordinator's link heard ugv3, then declared it lost and its bridge went: `--once`
    started afterwards lists it as LOST with the time, from the coordinator's roster."""
    from fleet.events import VehicleLost
    from fleet.link import FleetLink

    endpoint = loopback_endpoint()
    got = threading.Event()
    link = FleetLink(ZenohSettings(listen=(endpoint,)), on_status=lambda st, now: got.set(),
                     on_alive=lambda v, present, now: None)
    link.open()
    try:
        bridge = open_session(ZenohSettings(connect=(endpoint,)))
        token = bridge.liveliness().declare_token(keys.alive("ugv3"))
        deadline = time.monotonic() + 20
        while not got.is_set():
            assert time.monotonic() < deadline, "the coordinator's link heard no status"
            bridge.put(keys.status("ugv3"), _status("ugv3", mode="AUTO", x_m=7.0, y_m=8.0).to_json())
            got.wait(0.1)
        token.undeclare()
        bridge.close()
        link.publish_event(VehicleLost(vehicle="ugv3", cause="liveliness", detail="liveliness token gone"))
        out = _status_once(endpoint, 1.0)
    finally:
        link.close()
    assert out.returncode == 0, out.stdout + out.stderr
    row = _row(out, "ugv3")
    assert "LOST" in row and "lost " in row and "7.0, 8.0" in row, row
    assert re.search(r"lost \d\d:\d\d:\d\d \(\d+ s ago\)", row), row
