"""The mock rover on a serial line: a pty it opens, a device it is given (one end of a pty pair
the test opens with os.openpty, or of a socat pair), spoken to by pymavlink."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from contextlib import contextmanager

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from fleet.mock import MockFleet, RoverSpec  # noqa: E402

HOME = dict(home_lat_deg=47.3977, home_lon_deg=8.5456, home_alt_m=488.0)


class _FdFile:
    """What pymavlink's encoder writes to: the master end of the test's pty pair."""

    def __init__(self, fd: int) -> None:
        self.fd = fd

    def write(self, buf: bytes) -> None:
        os.write(self.fd, buf)


def _recv(fd: int, parser, kind: str, timeout_s: float = 5.0, cond=lambda m: True):
    import select

    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if not ready:
            continue
        for msg in parser.parse_buffer(os.read(fd, 4096)) or []:
            if msg.get_type() == kind and cond(msg):
                return msg
    return None


@contextmanager
def _mock_on(device: str, sysid: int = 4):
    argv = [sys.executable, "-m", "fleet.mock", "--serial", device, "--spec", RoverSpec(sysid=sysid, **HOME).to_json()]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)
    try:
        ready = json.loads(proc.stdout.readline())
        assert ready["ready"] and ready["serial"] == device
        yield proc
    finally:
        proc.terminate()
        proc.wait(timeout=10)
        proc.stdout.close()


def test_the_mock_serves_a_device_given_one_end_of_a_pty_pair_pymavlink_on_the_other():
    import tty

    master, slave = os.openpty()
    tty.setraw(master)
    try:
        with _mock_on(os.ttyname(slave)):
            gcs = mavlink.MAVLink(_FdFile(master), 245, 190)
            hb = _recv(master, gcs, "HEARTBEAT", cond=lambda m: m.get_srcSystem() == 4)
            assert hb is not None and hb.autopilot == 3
            items = [gcs.mission_item_int_encode(4, 1, i, 6, 16, int(i == 0), 1, 0, 0, 0, 0,
                                                 473977000 + 100 * i, 85456000, 0.0, 0) for i in range(3)]
            gcs.mission_count_send(4, 1, 3, 0)
            for _ in range(3):
                req = _recv(master, gcs, "MISSION_REQUEST")
                assert req is not None, "no MISSION_REQUEST over the line"
                gcs.send(items[req.seq])
            assert _recv(master, gcs, "MISSION_ACK").type == 0
            gcs.mission_request_list_send(4, 1, 0)
            assert _recv(master, gcs, "MISSION_COUNT").count == 3
            gcs.mission_request_int_send(4, 1, 2, 0)
            back = _recv(master, gcs, "MISSION_ITEM_INT", cond=lambda m: m.seq == 2)
            assert (back.x, back.y) == (473977200, 85456000)
    finally:
        os.close(master)
        os.close(slave)


def test_the_mock_opens_a_pty_and_a_client_may_close_and_come_back():
    from mission_io import MavLink

    with MockFleet.spawn([RoverSpec(sysid=5, **HOME)], transport="serial") as fleet:
        rover = fleet.rovers[0]
        assert rover.device.startswith("/dev/pts/") and rover.port == 0
        for _ in range(2):
            with MavLink(f"serial:{rover.device}:57600") as link:
                assert link.wait_heartbeat(5, timeout=5).autopilot == 3
