"""A rover process: messages routed by target system, a group in your own asyncio loop, drops and hangs on
demand, no rover outliving its parent."""

from __future__ import annotations

import time

import pytest

from fleet.mock import MockFleet, RoverSpec


LAT, LON, ALT = 47.3977, 8.5456, 488.25
HOME = dict(home_lat_deg=LAT, home_lon_deg=LON, home_alt_m=ALT)
FLAT_HOME = dict(home_lat_deg=LAT, home_lon_deg=LON)


def _heartbeats(g, seconds: float, sysid: int = 1) -> int:
    return len(g.collect("HEARTBEAT", seconds, sysid=sysid))


def test_messages_for_other_systems_are_ignored(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, **HOME), RoverSpec(sysid=2, **HOME)], shared_port=True) as fleet:
        g = gcs(fleet.rovers[0].url)
        assert g.command(2, 400, 1).result == 0                      # arm sysid 2 only
        armed = {}
        deadline = time.monotonic() + 3
        while len(armed) < 2 and time.monotonic() < deadline:
            hb = g.recv("HEARTBEAT", 1)
            if hb is not None and hb.get_srcSystem() in (1, 2):
                armed[hb.get_srcSystem()] = bool(hb.base_mode & 128)
        assert armed == {1: False, 2: True}
        assert g.upload(1, [g.item(1, i, LAT, LON, current=int(i == 0)) for i in range(5)])[0] == 0
        g.mav.mission_request_list_send(2, 1, 0)
        assert g.recv("MISSION_COUNT", 2, sysid=2).count == 1          # sysid 2: still just its home


def test_rover_group_in_your_own_asyncio_loop():
    import asyncio
    import os

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from fleet.mock import RoverGroup

    async def scenario():
        group = RoverGroup([RoverSpec(sysid=4, home_lat_deg=LAT, home_lon_deg=LON)], transport="udp",
                           host="127.0.0.1", port=0, signing_key=None)
        task = asyncio.create_task(group.run())
        port = await group.started()
        loop = asyncio.get_running_loop()
        got: asyncio.Queue = asyncio.Queue()
        parser = mavlink.MAVLink(None, 245, 190)

        class Client(asyncio.DatagramProtocol):
            def datagram_received(self, data, addr):
                for msg in parser.parse_buffer(data) or []:
                    got.put_nowait(msg)

        transport, _ = await loop.create_datagram_endpoint(Client, remote_addr=("127.0.0.1", port))
        try:
            transport.sendto(parser.heartbeat_encode(6, 8, 0, 0, 0).pack(parser))
            while True:
                msg = await asyncio.wait_for(got.get(), 3)
                if msg.get_type() == "HEARTBEAT":
                    return msg
        finally:
            transport.close()
            group.stop()
            await asyncio.wait_for(task, 3)

    hb = asyncio.run(scenario())
    assert hb.get_srcSystem() == 4 and hb.type == 10


def test_drop_at_a_given_time_then_signal_drop_and_back(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, drop_at_s=4.0, **FLAT_HOME)]) as fleet:
        started = time.monotonic()
        rover = fleet.rovers[0]
        g = gcs(rover.url)
        assert g.recv("HEARTBEAT", 3.0, sysid=1) is not None
        time.sleep(max(0.0, started + 4.2 - time.monotonic()))   # past drop_at_s (the rover started before `started`)
        g.drain()
        assert _heartbeats(g, 1.5) == 0 and rover.alive()
        assert g.command(1, 400, 1, timeout=0.5) is None       # input ignored too
        rover.undrop()
        g.heartbeat()
        assert g.recv("HEARTBEAT", 2.0, sysid=1) is not None


def test_signal_drop_hang_resume_kill(gcs):
    with MockFleet.spawn([RoverSpec(sysid=1, **FLAT_HOME)]) as fleet:
        rover = fleet.rovers[0]
        g = gcs(rover.url)
        assert g.recv("HEARTBEAT", 2, sysid=1) is not None
        for silence, back in ((rover.drop, rover.undrop), (rover.hang, rover.resume)):
            silence()
            time.sleep(0.2)
            g.drain()
            assert _heartbeats(g, 1.3) == 0 and rover.alive(), silence.__name__
            back()
            assert g.recv("HEARTBEAT", 2, sysid=1) is not None, back.__name__
        rover.kill()
        assert not rover.alive() and rover._proc.popen.returncode == -9
        g.drain()
        assert _heartbeats(g, 1.2) == 0


def test_rover_process_stops_when_its_parent_dies():
    import os
    import signal
    import subprocess
    import sys

    code = ("from fleet.mock import MockFleet, RoverSpec\n"
            "import time\n"
            "f = MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=1.0, home_lon_deg=2.0)])\n"
            "print(f.rovers[0].pid, flush=True)\n"
            "time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        rover_pid = int(parent.stdout.readline())
        parent.send_signal(signal.SIGKILL)               # no cleanup at all
        parent.wait(timeout=5)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            try:
                os.kill(rover_pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            os.kill(rover_pid, signal.SIGKILL)
            pytest.fail("the rover outlived its parent by 5 s")
    finally:
        if parent.poll() is None:
            parent.kill()
        parent.stdout.close()
