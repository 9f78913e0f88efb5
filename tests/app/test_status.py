"""``mtusp status``: the live view reads the fleet's real Zenoh keys."""

import json
import subprocess
import sys
import threading
import time

import pytest

from fleet import keys
from fleet.records import VehicleStatus
from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session
from mtusp.app.procs import child_env
from mtusp.app.status import FleetView


def _status(vid: str, **kw) -> VehicleStatus:
    base = dict(vehicle=vid, sysid=1, time_ns=time.time_ns(), x_m=3.0, y_m=4.5, mode="AUTO", armed=True,
                battery_remaining_pct=87.0, mission_seq_current=5, waypoint_reached=3, plan_version=2,
                ground_speed_m_s=1.2, heartbeat_fresh=True)
    base.update(kw)
    return VehicleStatus(**base)


def test_view_table_shows_progress_against_the_current_plan():
    view = FleetView()
    view.on_status(_status("ugv1").to_json())
    view.on_plan(json.dumps({"version": 2, "reason": "dropout",
                             "plan": {"vehicles": [{"id": "ugv1", "waypoints": [[0, 0]] * 10}]}}).encode())
    view.on_alive("ugv1", True)
    view.on_alive("ugv2", False)
    lines = view.table(stale_after_s=2.0)
    row = next(line for line in lines if line.startswith("ugv1"))
    assert "AUTO" in row and "yes" in row and "87 %" in row and "4/10" in row and "up" in row
    assert "STALE" not in row
    lost = next(line for line in lines if line.startswith("ugv2"))
    assert "never" in lost and "lost" in lost
    assert lines[-1].startswith("plan v2")
    stale = view.table(stale_after_s=2.0, now=time.monotonic() + 5)
    assert "STALE" in next(line for line in stale if line.startswith("ugv1"))


def test_bad_payloads_are_ignored():
    view = FleetView()
    view.on_status(b"not json")
    view.on_plan(b"{}")
    view.on_event(b"[1, 2]")
    assert view.rows == {} and view.plan_lengths == {}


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
    from mtusp.app.status import fetch_plan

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
