"""``mtusp mock-fleet``: one line per rover, reachable at the printed URL, Ctrl-C stops everything."""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import threading

from tests.fleet.mock.conftest import gcs  # noqa: F401  (the fixture)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


LINE = re.compile(r"^ugv(\d+) sysid=(\d+) url=(udpout:127\.0\.0\.1:(\d+)) mavsdk_url=udpout://127\.0\.0\.1:(\d+) "
                  r"pid=(\d+)$")


def test_mock_fleet_prints_urls_and_stops_on_ctrl_c(gcs):
    proc = subprocess.Popen([sys.executable, "-m", "mtusp", "mock-fleet", "--count", "2", "--base-port", "0",
                             "--home", "47.3977,8.5456", "--time-scale", "5", "--speed", "3"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines: queue.Queue = queue.Queue()
        threading.Thread(target=lambda: [lines.put(line.strip()) for line in proc.stdout], daemon=True).start()
        lines = [lines.get(timeout=20), lines.get(timeout=5)]
        matches = [LINE.match(line) for line in lines]
        assert len(lines) == 2 and all(matches), lines
        assert [int(m.group(2)) for m in matches] == [1, 2]
        pids = [int(m.group(6)) for m in matches]
        g = gcs(matches[1].group(3))
        hb = g.recv("HEARTBEAT", 3, sysid=2)
        assert hb is not None and hb.type == 10
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=10) == 0
        assert not any(_alive(pid) for pid in pids)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)


def test_mock_fleet_bad_input_is_one_line_and_exit_2():
    for args, needle in ((["--home", "91,8"], "--home"), (["--count", "0"], "--count"),
                         (["--signing-key", "/nonexistent/key"], "signing key file"),
                         (["--count", "3", "--robot-radius", "0.3,0.4"], "2 values for 3 rovers"),
                         (["--robot-radius", "0"], "every radius must be a number > 0")):
        out = subprocess.run([sys.executable, "-m", "mtusp", "mock-fleet", *args], capture_output=True,
                             text=True, timeout=20)
        assert out.returncode == 2, out
        assert out.stderr.count("\n") == 1 and needle in out.stderr and "mtusp mock-fleet: error:" in out.stderr


def test_mock_fleet_on_a_busy_port_says_so_in_one_line_without_traceback():
    import socket
    import subprocess
    import sys

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        out = subprocess.run([sys.executable, "-m", "mtusp", "mock-fleet", "--count", "2", "--base-port",
                              str(port - 1)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    assert f"cannot listen on udp 127.0.0.1:{port}: Address already in use" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 2, out.stderr


def test_mock_fleet_frame_sets_the_sitl_model_parameters():
    """--frame car is SITL's MODEL=rover: car steering and its defaults, read back over MAVLink."""
    from mission_io.link import MavLink
    from mission_io.params import VehicleParams

    proc = subprocess.Popen([sys.executable, "-m", "mtusp", "mock-fleet", "--count", "1", "--base-port", "0",
                             "--frame", "car"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        m = LINE.match(line.strip())
        assert m, line
        with MavLink(m.group(3)) as link:
            link.wait_heartbeat(1, 10.0)
            params = VehicleParams(link, 1)
            got = params.read_many(["WP_SPEED", "WP_RADIUS", "SERVO1_FUNCTION", "SERVO3_FUNCTION"])
        assert got["WP_SPEED"].value == 5 and got["WP_RADIUS"].value == 3
        assert (got["SERVO1_FUNCTION"].value, got["SERVO3_FUNCTION"].value) != (73, 74)  # not skid
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)


def test_mock_fleet_rovers_driven_at_each_other_collide(gcs):
    """`mtusp mock-fleet`: two rovers 12 m apart (radii 0.3 and 0.4) sent at each other both stop in
    HOLD and say "Collision ..." (CRITICAL) to a pymavlink client."""
    proc = subprocess.Popen([sys.executable, "-m", "mtusp", "mock-fleet", "--count", "2", "--base-port", "0",
                             "--home", "47.3977,8.5456", "--spacing-m", "12", "--time-scale", "5",
                             "--robot-radius", "0.3,0.4"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        lines: queue.Queue = queue.Queue()
        threading.Thread(target=lambda: [lines.put(line.strip()) for line in proc.stdout], daemon=True).start()
        urls = [LINE.match(lines.get(timeout=20)).group(3), LINE.match(lines.get(timeout=5)).group(3)]
        g = [gcs(url) for url in urls]
        homes = [g[k].recv("GLOBAL_POSITION_INT", 3, sysid=k + 1) for k in range(2)]
        for k in range(2):
            other = homes[1 - k]
            assert g[k].command(k + 1, 400, 1).result == 0
            g[k].mav.command_int_send(k + 1, 1, 0, 192, 0, 0, -1, 1, 0, 0, other.lat, other.lon, 0)
        for k in range(2):
            text = g[k].recv("STATUSTEXT", 15, sysid=k + 1, cond=lambda m: m.text.startswith("Collision"))
            assert text is not None and text.severity == 2
            assert text.text.startswith(f"Collision with system {2 - k}, centres 0.70 m"), text.text
            assert g[k].recv("HEARTBEAT", 3, sysid=k + 1, cond=lambda m: m.custom_mode == 4) is not None   # HOLD
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=10)
