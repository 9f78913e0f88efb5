"""Benchmark: what the loopback mock rover (fleet.mock) costs and how fast it answers (issue 3).

Protocol:

1. **CPU of 20 rovers.** ``--rovers`` (20) mock rovers, ArduPilot flavour, each its own
   process with its own UDP port (``--shared-port``: all in one process). One ground-station
   thread owns one UDP socket per rover, sends each a HEARTBEAT every second (so the rovers
   stream to it) and counts what comes back by message id. CPU = user + system time of the rover
   processes from ``/proc/<pid>/stat`` over a ``--window`` (5 s) wall-clock window, expressed in
   percent of one core; ``--windows`` (3) windows, median reported. Baseline in the same run:
   the same processes before any ground station has spoken to them (they stream to nobody).
   Also reported: the heartbeat and GLOBAL_POSITION_INT rates received per rover (targets 1 and
   5 Hz). Target: < 50 % of one core for all 20 together.
2. **100-item upload.** One rover; a pymavlink client (``mavutil``, UDP) uploads 100
   NAV_WAYPOINT items ``--repeats`` (30) times: MISSION_COUNT, answer each MISSION_REQUEST,
   stop at MISSION_ACK; wall clock from sending MISSION_COUNT to receiving the ACK. Baseline
   in the same run: 100 sequential COMMAND_LONG / COMMAND_ACK round trips on the same link
   (the floor for a request-reply protocol of 100 exchanges). Then MAVSDK's
   ``MissionRaw.upload_mission`` of the same items to the same rover, ``--repeats`` times.
   Target: < 50 ms median.

Run: ``python tools/bench_mock.py`` (about 40 s; ``--quick`` for a smoke run). The machine is
shared: figures vary with what else runs; the medians are what the note reports.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import select
import socket
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from fleet.mock import MockFleet, RoverSpec  # noqa: E402

LAT, LON = 47.3977, 8.5456
_TICK = os.sysconf("SC_CLK_TCK")


# what the mock itself costs, not ArduPilot's ~20 ms an item pace (RoverSpec default)
UNPACED = dict(upload_item_interval_ms=0.0)

def _cpu_s(pids: list[int]) -> float:
    total = 0
    for pid in pids:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        total += int(fields[11]) + int(fields[12])   # utime, stime (fields 14, 15 of stat)
    return total / _TICK


class _Station(threading.Thread):
    """One UDP socket per rover; heartbeats out every second, counts messages in by id."""

    def __init__(self, ports: list[int]) -> None:
        super().__init__(daemon=True)
        self.socks = []
        for port in ports:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.connect(("127.0.0.1", port))
            s.setblocking(False)
            self.socks.append(s)
        enc = mavlink.MAVLink(None, 245, 190)
        self.heartbeat = enc.heartbeat_encode(6, 8, 0, 0, 0).pack(enc)
        self.counts: dict[int, int] = {}
        self.talking = threading.Event()
        self.stop = threading.Event()

    def run(self) -> None:
        next_hb = 0.0
        while not self.stop.is_set():
            now = time.monotonic()
            if self.talking.is_set() and now >= next_hb:
                for s in self.socks:
                    s.send(self.heartbeat)
                next_hb = now + 1.0
            readable, _, _ = select.select(self.socks, [], [], 0.1)
            for s in readable:
                try:
                    while True:
                        data = s.recv(2048)
                        if len(data) >= 10 and data[0] == 0xFD:
                            msg_id = data[7] | data[8] << 8 | data[9] << 16
                            self.counts[msg_id] = self.counts.get(msg_id, 0) + 1
                except (BlockingIOError, ConnectionRefusedError):
                    pass


def bench_cpu(n: int, window_s: float, windows: int, shared_port: bool) -> None:
    specs = [RoverSpec(sysid=i + 1, home_lat_deg=LAT, home_lon_deg=LON + 1e-4 * i, **UNPACED) for i in range(n)]
    with MockFleet.spawn(specs, shared_port=shared_port) as fleet:
        pids = sorted({r.pid for r in fleet.rovers})
        station = _Station(sorted({r.port for r in fleet.rovers}))
        station.start()
        time.sleep(1.0)

        def measure() -> float:
            c0, t0 = _cpu_s(pids), time.monotonic()
            time.sleep(window_s)
            return 100.0 * (_cpu_s(pids) - c0) / (time.monotonic() - t0)

        idle = [measure() for _ in range(windows)]
        station.talking.set()
        time.sleep(1.5)
        before = dict(station.counts)
        t0 = time.monotonic()
        busy = [measure() for _ in range(windows)]
        elapsed = time.monotonic() - t0
        station.stop.set()
        station.join(timeout=2)
        rate = {k: (station.counts.get(k, 0) - before.get(k, 0)) / elapsed / n for k in (0, 33, 32, 1)}
    layout = "one shared port, 1 process" if shared_port else f"{len(pids)} processes"
    print(f"CPU, {n} rovers ({layout}), {windows} windows of {window_s:.0f} s:")
    print(f"  streaming to a ground station: median {statistics.median(busy):.1f} % of one core "
          f"(windows {', '.join(f'{v:.1f}' for v in busy)}); {statistics.median(busy) / n:.2f} % per rover")
    idle_median = statistics.median(idle)
    ratio = f"streaming / baseline {statistics.median(busy) / idle_median:.1f}x" if idle_median >= 0.1 else "n/a"
    print(f"  baseline, nobody listening:    median {idle_median:.1f} % ({ratio})")
    print(f"  received per rover: HEARTBEAT {rate[0]:.2f} Hz, GLOBAL_POSITION_INT {rate[33]:.2f} Hz, "
          f"LOCAL_POSITION_NED {rate[32]:.2f} Hz, SYS_STATUS {rate[1]:.2f} Hz")


def _items(conn, n: int) -> list:
    return [conn.mav.mission_item_int_encode(1, 1, i, 6, 16, int(i == 0), 1, 0, 0, 0, 0,
                                             int((LAT + i * 1e-5) * 1e7), int(LON * 1e7), 0.0, 0)
            for i in range(n)]


def _upload_once(conn, items: list) -> float:
    t0 = time.perf_counter()
    conn.mav.mission_count_send(1, 1, len(items), 0)
    while True:
        msg = conn.recv_match(type=["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True,
                              timeout=2)
        if msg is None:
            raise TimeoutError("upload stalled")
        if msg.get_type() == "MISSION_ACK":
            if msg.type != 0:
                raise RuntimeError(f"upload refused: {msg.type}")
            return time.perf_counter() - t0
        conn.mav.send(items[msg.seq])


def _round_trips(conn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        conn.mav.command_long_send(1, 1, 511, 0, 148, 0, 0, 0, 0, 0, 0)   # SET_MESSAGE_INTERVAL: no output
        if conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=2) is None:
            raise TimeoutError("no COMMAND_ACK")
    return time.perf_counter() - t0


def bench_upload(n_items: int, repeats: int) -> None:
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=LAT, home_lon_deg=LON, **UNPACED)]) as fleet:
        rover = fleet.rovers[0]
        conn = mavutil.mavlink_connection(rover.url, source_system=245, source_component=190,
                                          dialect="ardupilotmega")
        conn.mav.heartbeat_send(6, 8, 0, 0, 0)
        conn.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        items = _items(conn, n_items)
        _upload_once(conn, items)                                  # warm-up
        uploads = [_upload_once(conn, items) for _ in range(repeats)]
        trips = [_round_trips(conn, n_items) for _ in range(repeats)]
        conn.close()
        mavsdk_times = asyncio.run(_mavsdk_uploads(rover.mavsdk_url, n_items, repeats))
    up, rt = statistics.median(uploads), statistics.median(trips)
    print(f"{n_items}-item upload, {repeats} repeats, pymavlink client over UDP loopback:")
    print(f"  upload: median {up * 1000:.1f} ms (min {min(uploads) * 1000:.1f}, max {max(uploads) * 1000:.1f})")
    print(f"  baseline {n_items} COMMAND_LONG/ACK round trips: median {rt * 1000:.1f} ms "
          f"(upload / baseline {up / rt:.2f})")
    if mavsdk_times:
        md = statistics.median(mavsdk_times)
        print(f"  MAVSDK MissionRaw.upload_mission: median {md * 1000:.1f} ms "
              f"(min {min(mavsdk_times) * 1000:.1f}, max {max(mavsdk_times) * 1000:.1f})")


async def _mavsdk_uploads(url: str, n_items: int, repeats: int) -> list[float]:
    try:
        from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
        from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
        from mavsdk.plugins.mission_raw import MissionItem
    except ImportError:
        return []
    items = [MissionItem(i, 6, 16, int(i == 0), 1, 0.0, 0.0, 0.0, 0.0, int((LAT + i * 1e-5) * 1e7),
                         int(LON * 1e7), 0.0, 0) for i in range(n_items)]
    config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(config) as mavsdk:
        await mavsdk.add_any_connection(url)
        deadline = time.monotonic() + 10
        system = None
        while system is None and time.monotonic() < deadline:
            for s in await mavsdk.get_systems():
                if await s.is_connected() and (await s.autopilot_type()).name != "UNKNOWN":
                    system = s
            await asyncio.sleep(0.1)
        if system is None:
            raise TimeoutError("MAVSDK did not discover the rover")
        raw = MissionRawAsync(system)
        await raw.upload_mission(items)                              # warm-up
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            await raw.upload_mission(items)
            out.append(time.perf_counter() - t0)
        return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rovers", type=int, default=20)
    parser.add_argument("--window", type=float, default=5.0, help="seconds per CPU window")
    parser.add_argument("--windows", type=int, default=3)
    parser.add_argument("--items", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--shared-port", action="store_true", help="all rovers in one process on one port")
    parser.add_argument("--quick", action="store_true", help="smoke run: 4 rovers, 1 s windows, 5 repeats")
    args = parser.parse_args()
    if args.quick:
        args.rovers, args.window, args.windows, args.repeats = 4, 1.0, 1, 5
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, load average "
          f"{', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    bench_cpu(args.rovers, args.window, args.windows, args.shared_port)
    bench_upload(args.items, args.repeats)


if __name__ == "__main__":
    main()
