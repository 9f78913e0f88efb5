"""Benchmark: the CPU cost of logging a fleet run to MCAP, and the replay speed.

Protocol (issue 6):

1. **Logging cost.** A simulated run of ``--rovers`` rovers (default 20), each with a status at
   ``--status-hz`` (5), a LocationFix with every status, and ``--frames-hz`` (30) raw MAVLink
   frames per second (real pymavlink-encoded HEARTBEAT, GLOBAL_POSITION_INT, ATTITUDE,
   SYS_STATUS, MISSION_CURRENT frames, half rx, half tx), paced in real time for ``--seconds``.
   The same run is done without logging (baseline) and with logging, alternating, ``--rounds``
   times. The cost is the process CPU time (user+sys, all threads) added by logging, divided by
   the run's wall time: a fraction of one core. Also reported: CPU microseconds per logged
   message from a tight loop (no pacing), and that figure times the run's message rate.
2. **Replay speed.** A recording of ``--replay-seconds`` (60) of the same fleet is written with
   synthetic timestamps and replayed with ``speed=inf`` on a real Zenoh session (peer, loopback
   TCP) while a second session subscribes and counts; speed = recorded span / wall time. Done
   for the default topics (status, events, plans) and with the raw MAVLink added. Finally a
   replay at ``--speed 100`` checks that it keeps pace (wall time vs span / 100).

Run: ``python tools/bench_log.py`` (about 1-2 minutes; ``--quick`` for a short smoke run).
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("MAVLINK20", "1")

from fleet.records import VehicleStatus  # noqa: E402
from mission_io.mcaplog import RunLog  # noqa: E402


def make_frames(sysid: int) -> list[bytes]:
    """A few real MAVLink 2 frames as a rover's autopilot would send them."""
    from pymavlink.dialects.v20 import ardupilotmega as mav2

    m = mav2.MAVLink(None, srcSystem=sysid, srcComponent=1)
    msgs = [
        m.heartbeat_encode(mav2.MAV_TYPE_GROUND_ROVER, mav2.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 10, 4),
        m.global_position_int_encode(1000, 593000000, 180000000, 12000, 500, 10, 20, 0, 9000),
        m.attitude_encode(1000, 0.01, 0.02, 1.5, 0.0, 0.0, 0.1),
        m.sys_status_encode(0, 0, 0, 500, 12000, 300, 80, 0, 0, 0, 0, 0, 0),
        m.mission_current_encode(3),
    ]
    return [bytes(x.pack(m)) for x in msgs]


class Fleet:
    """The simulated fleet: what a run produces each tick, logged or not."""

    def __init__(self, rovers: int, status_hz: float, frames_hz: float):
        self.vehicles = [f"ugv{i + 1}" for i in range(rovers)]
        self.frames = {v: make_frames(i + 1) for i, v in enumerate(self.vehicles)}
        self.status_hz, self.frames_hz = status_hz, frames_hz
        self.k = 0

    def status(self, v: str, t: int) -> dict:
        self.k += 1
        return VehicleStatus(vehicle=v, sysid=1, time_ns=t, latitude_deg=59.3 + self.k * 1e-9,
                             longitude_deg=18.0, altitude_m=12.0, x_m=float(self.k % 100), y_m=3.0,
                             heading_deg=90.0, ground_speed_m_s=1.5, mode="AUTO", armed=True,
                             battery_remaining_pct=80.0, mission_seq_current=3, waypoint_reached=2,
                             plan_version=1, last_heartbeat_ns=t, heartbeat_fresh=True).to_dict()

    def run(self, seconds: float, log: RunLog | None) -> tuple[float, float, int]:
        """Paced run; returns (wall s, process CPU s, messages logged)."""
        tick_s = 1.0 / max(self.status_hz, self.frames_hz)
        status_every = max(1, round(self.frames_hz / self.status_hz)) if self.frames_hz >= self.status_hz else 1
        n = 0
        cpu0, wall0 = time.process_time(), time.monotonic()
        next_t = wall0
        tick = 0
        while time.monotonic() - wall0 < seconds:
            t = time.time_ns()
            for v in self.vehicles:
                frames = self.frames[v]
                raw = frames[tick % len(frames)]
                if tick % status_every == 0:
                    s = self.status(v, t)
                    if log is not None:
                        log.status(v, s, t_ns=t)
                        log.fix(v, s["latitude_deg"], s["longitude_deg"], s["altitude_m"], t_ns=t)
                        n += 2
                if log is not None:
                    log.mavlink(v, "rx" if tick % 2 == 0 else "tx", raw, t_ns=t)
                    n += 1
            tick += 1
            next_t += tick_s
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        return time.monotonic() - wall0, time.process_time() - cpu0, n


def bench_logging(args, tmp: Path) -> None:
    fleet = Fleet(args.rovers, args.status_hz, args.frames_hz)
    rate = args.rovers * (2 * args.status_hz + args.frames_hz)
    print(f"## logging: {args.rovers} rovers, status {args.status_hz} Hz (+ fix), {args.frames_hz} MAVLink "
          f"frames/s each = {rate:.0f} messages/s, {args.seconds} s per run, {args.rounds} rounds")
    base, logged, sizes = [], [], []
    for r in range(args.rounds):
        wall, cpu, _ = fleet.run(args.seconds, None)
        base.append(cpu / wall)
        path = tmp / f"run{r}.mcap"
        with RunLog(path) as log:
            wall, cpu, n = fleet.run(args.seconds, log)
        logged.append(cpu / wall)
        sizes.append(path.stat().st_size / wall)
        print(f"  round {r + 1}: baseline {base[-1]:.4f} core, with log {logged[-1]:.4f} core "
              f"({n} messages, {sizes[-1] / 1024:.0f} KiB/s)")
    added = [b - a for a, b in zip(base, logged)]
    print(f"  median baseline {statistics.median(base):.4f} core, with log {statistics.median(logged):.4f} core; "
          f"added by logging: median {statistics.median(added) * 100:.2f}% of one core "
          f"(min {min(added) * 100:.2f}%, max {max(added) * 100:.2f}%); file {statistics.median(sizes) / 1024:.0f} KiB/s")
    # tight loop: CPU per message without pacing
    per_msg = []
    for r in range(args.rounds):
        path = tmp / f"tight{r}.mcap"
        t = time.time_ns()
        frames = fleet.frames[fleet.vehicles[0]]
        statuses = [fleet.status(v, t) for v in fleet.vehicles]
        n = 0
        cpu0 = time.process_time()
        with RunLog(path) as log:
            for k in range(args.tight):
                for i, v in enumerate(fleet.vehicles):
                    t += 1000
                    if k % 6 == 0:
                        s = statuses[i]
                        log.status(v, s, t_ns=t)
                        log.fix(v, s["latitude_deg"], s["longitude_deg"], s["altitude_m"], t_ns=t)
                        n += 2
                    log.mavlink(v, "rx", frames[k % len(frames)], t_ns=t)
                    n += 1
        per_msg.append((time.process_time() - cpu0) / n)
    us = statistics.median(per_msg) * 1e6
    print(f"  tight loop: median {us:.1f} us CPU per message -> {us * rate / 1e4:.2f}% of one core at {rate:.0f} msg/s")


def write_recording(path: Path, args) -> float:
    fleet = Fleet(args.rovers, args.status_hz, args.frames_hz)
    t0 = 1_700_000_000_000_000_000
    span_ns = int(args.replay_seconds * 1e9)
    frame_dt = int(1e9 / args.frames_hz)
    status_every = max(1, round(args.frames_hz / args.status_hz))
    with RunLog(path) as log:
        log.plan({"vehicles": []}, 0, "initial", t_ns=t0)
        k = 0
        for t in range(t0, t0 + span_ns + 1, frame_dt):
            for v in fleet.vehicles:
                if k % status_every == 0:
                    s = fleet.status(v, t)
                    log.status(v, s, t_ns=t)
                    log.fix(v, s["latitude_deg"], s["longitude_deg"], s["altitude_m"], t_ns=t)
                log.mavlink(v, "rx", fleet.frames[v][k % 5], t_ns=t)
            if k % int(args.frames_hz * 10) == 0:
                log.event("tick", t_ns=t)
            k += 1
        log.plan({"vehicles": []}, 1, "final", t_ns=t0 + span_ns)
    return args.replay_seconds


def bench_replay(args, tmp: Path) -> None:
    from fleet.replay import replay
    from fleet.zconfig import ZenohSettings, loopback_endpoint, open_session

    path = tmp / "recording.mcap"
    span = write_recording(path, args)
    endpoint = loopback_endpoint()
    sub_s = open_session(ZenohSettings(listen=(endpoint,)))
    pub_s = open_session(ZenohSettings(connect=(endpoint,)))
    received = [0]
    lock = threading.Lock()

    def on(_sample):
        with lock:
            received[0] += 1

    sub = sub_s.declare_subscriber("mtusp/**", on)
    try:
        deadline = time.monotonic() + 10
        while not list(pub_s.info.peers_zid()) and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(0.3)
        print(f"## replay: {span:.0f} s recording of {args.rovers} rovers ({path.stat().st_size / 1e6:.1f} MB), "
              f"{args.rounds} rounds each")
        for label, topics in (("status+events+plans", None), ("plus raw MAVLink", ["/fleet/*/status", "/events",
                                                                                     "/plan", "/mavlink/*"])):
            speeds = []
            for _ in range(args.rounds):
                with lock:
                    received[0] = 0
                cpu0 = time.process_time()
                res = replay(path, pub_s, speed=math.inf, topics=topics)
                cpu_s = time.process_time() - cpu0
                deadline = time.monotonic() + 10
                while time.monotonic() < deadline:
                    with lock:
                        if received[0] >= res.messages:
                            break
                    time.sleep(0.01)
                speeds.append(res.speedup)
                with lock:
                    got = received[0]
                print(f"  {label}: {res.messages} messages in {res.wall_s:.3f} s = {res.speedup:.0f}x real time "
                      f"({res.messages / res.wall_s:.0f} msg/s; process CPU {cpu_s:.3f} s incl. the subscriber, "
                      f"{span / cpu_s:.0f}x per CPU second); subscriber got {got}")
            print(f"  {label}: median {statistics.median(speeds):.0f}x real time")
        res = replay(path, pub_s, speed=100.0)
        print(f"  --speed 100 (default topics): {res.wall_s:.3f} s wall for {span:.0f} s recorded "
              f"(ideal {span / 100:.3f} s) = {res.speedup:.1f}x")
    finally:
        sub.undeclare()
        pub_s.close()
        sub_s.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rovers", type=int, default=20)
    ap.add_argument("--status-hz", type=float, default=5.0)
    ap.add_argument("--frames-hz", type=float, default=30.0)
    ap.add_argument("--seconds", type=float, default=8.0, help="wall seconds per paced run")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--tight", type=int, default=3000, help="ticks of the unpaced loop")
    ap.add_argument("--replay-seconds", type=float, default=60.0)
    ap.add_argument("--quick", action="store_true", help="short runs, for a smoke test")
    args = ap.parse_args()
    if args.quick:
        args.seconds, args.rounds, args.tight, args.replay_seconds = 1.0, 1, 300, 5.0
    with tempfile.TemporaryDirectory() as d:
        bench_logging(args, Path(d))
        bench_replay(args, Path(d))
    return 0


if __name__ == "__main__":
    sys.exit(main())
