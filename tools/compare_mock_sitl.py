"""Drive the same missions on ArduPilot Rover SITL and on the mock rover; compare the tracks.

Protocol (one run per mission x configuration, each on a freshly started SITL instance):

1. Missions, in metres north/east of home, the rover starting at home facing north:
   ``square`` (a 10 m square, clockwise), ``zigzag`` (eight legs of 1-3 m with 90 and 135
   degree turns, like a plan on a 1 m cell map) and ``lanes`` (three 6 m lanes 2 m apart and a
   diagonal back; held out: the model's constants were fitted on the first two).
2. Configurations: ``car`` (SITL ``MODEL=rover``) and ``skid`` (``MODEL=rover-skid``), each at
   the SITL defaults (car WP_SPEED 5 WP_RADIUS 3; skid WP_SPEED 3 WP_RADIUS 3) and at
   WP_SPEED 1 WP_RADIUS 0.5. The mock gets ``RoverSpec(frame=...)`` and the same PARAM_SETs.
3. Each vehicle: wait until ready (SITL: GPS fix and EKF_STATUS_REPORT absolute position),
   PARAM_SET, upload (seq 0 is home), arm, mode AUTO (10); GLOBAL_POSITION_INT at 10 Hz of
   simulated time; record from AUTO until 3 s (simulated) after "Mission Complete" (or a
   timeout). Times are the rovers' own ``time_boot_ms`` (simulated time).
4. Figures per run: mission time (AUTO to "Mission Complete"), driven length (sum of
   distances between recorded positions), and the RMS track distance: every recorded
   position of one track to the nearest point of the other track's polyline, both ways,
   pooled (symmetric nearest-point RMS; it ignores timing, which the mission times show).

Run: ``python tools/compare_mock_sitl.py --sitl PATH/TO/SITL`` (the directory with
``run_rover_sitl.sh``; about 7 minutes at ``--speedup 5``). ``--save-sitl FILE`` keeps the SITL
tracks, ``--load-sitl FILE`` reuses them (then no SITL is needed). ``--plot FILE`` draws the
tracks overlaid. SITL instances ``--instance`` .. +1 are used and stopped after each run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil  # noqa: E402

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from fleet.mock import geo  # noqa: E402

HOME = (59.35, 18.07, 28.0)
MISSIONS = {
    "square": [(10.0, 0.0), (10.0, 10.0), (0.0, 10.0), (0.0, 0.0)],
    "zigzag": [(3.0, 0.0), (3.0, 1.0), (1.0, 1.0), (1.0, 2.0), (3.0, 2.0), (2.0, 3.0), (2.0, 5.0),
               (0.0, 5.0), (0.0, 3.0)],
    # held out: not used to fit the model's lags (lanes 2 m apart, a diagonal back)
    "lanes": [(6.0, 0.0), (6.0, 2.0), (0.0, 2.0), (0.0, 4.0), (6.0, 4.0), (0.0, 0.0)],
    # issue 21: "R" is MAV_CMD_DO_SET_REVERSE 1 (backwards to the waypoints after it), "F" is 0
    "reverse": [(8.0, 0.0), "R", (5.0, 0.5), (3.0, 1.0), "F", (8.0, 2.0)],
}
SET_REVERSE = {"R": 1.0, "F": 0.0}


def _nav(points) -> list:
    """The waypoints of a mission (its DO_SET_REVERSE markers left out)."""
    return [p for p in points if p not in SET_REVERSE]


@dataclass(frozen=True)
class Config:
    name: str
    frame: str                      # "car" | "skid"
    params: tuple                   # ((name, value), ...) set before the upload; () = defaults


CONFIGS = (
    Config("car-defaults", "car", ()),
    Config("car-1ms-r0.5", "car", (("WP_SPEED", 1.0), ("WP_RADIUS", 0.5))),
    Config("skid-defaults", "skid", ()),
    Config("skid-1ms-r0.5", "skid", (("WP_SPEED", 1.0), ("WP_RADIUS", 0.5))),
)


@dataclass(frozen=True)
class Track:
    t_s: list                       # simulated seconds since AUTO
    north_m: list
    east_m: list
    mission_s: float | None         # AUTO to "Mission Complete"; None: never completed


# ---------------------------------------------------------------- one vehicle
def _recv(conn, types, timeout_s: float, cond=None):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = conn.recv_match(type=types, blocking=True, timeout=min(0.2, max(deadline - time.monotonic(), 0.01)))
        if msg is not None and msg.get_srcSystem() == 1 and (cond is None or cond(msg)):
            return msg
    return None


def _command(conn, command: int, *params: float, timeout_s: float = 3.0):
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(1, 1, command, 0, *p)
    return _recv(conn, "COMMAND_ACK", timeout_s, cond=lambda m: m.command == command)


def _wait_sitl_ready(conn, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    fix = ekf = False
    last_hb = 0.0
    while time.monotonic() < deadline and not (fix and ekf):
        if time.monotonic() - last_hb > 0.5:
            conn.mav.heartbeat_send(6, 8, 0, 0, 0)
            last_hb = time.monotonic()
        msg = conn.recv_match(type=["GPS_RAW_INT", "EKF_STATUS_REPORT"], blocking=True, timeout=0.5)
        if msg is None:
            continue
        if msg.get_type() == "GPS_RAW_INT":
            fix = msg.fix_type >= 3
        else:
            ekf = (msg.flags & 16) and (msg.flags & 512)
    if not (fix and ekf):
        raise RuntimeError(f"SITL not ready after {timeout_s:.0f} s (gps fix {fix}, ekf {ekf})")


def _set_param(conn, name: str, value: float) -> None:
    for _ in range(5):
        conn.mav.param_set_send(1, 1, name.encode(), value, 9)
        got = _recv(conn, "PARAM_VALUE", 2.0, cond=lambda m: m.param_id == name)
        if got is not None and abs(got.param_value - value) < 1e-4:
            return
    raise RuntimeError(f"PARAM_SET {name}={value} not confirmed")


def _upload(conn, points_ne) -> None:
    lat0, lon0 = HOME[0] * 1e7, HOME[1] * 1e7
    items = [(lat0, lon0)] + [p if p in SET_REVERSE else geo.move_e7(lat0, lon0, *p) for p in points_ne]
    msgs = [conn.mav.mission_item_int_encode(1, 1, i, 2, 194, 0, 1, SET_REVERSE[p], 0, 0, 0, 0, 0, 0.0, 0)
            if p in SET_REVERSE else
            conn.mav.mission_item_int_encode(1, 1, i, 6, 16, int(i == 0), 1, 0, 0, 0, 0,
                                             int(round(p[0])), int(round(p[1])), 0.0, 0)
            for i, p in enumerate(items)]
    for _attempt in range(30):
        conn.mav.mission_count_send(1, 1, len(msgs), 0)
        while True:
            m = _recv(conn, ["MISSION_REQUEST", "MISSION_REQUEST_INT", "MISSION_ACK"], 5.0)
            if m is None:
                raise RuntimeError("upload: no answer")
            if m.get_type() == "MISSION_ACK":
                break
            conn.mav.send(msgs[m.seq])
        if m.type == 0:
            return
        time.sleep(1.0)          # NO_SPACE before the EKF is ready
    raise RuntimeError(f"upload refused: MISSION_ACK {m.type}")


def _drive(conn, config: Config, points_ne, *, rate_interval_us: float, timeout_s: float) -> Track:
    for name, value in config.params:
        _set_param(conn, name, value)
    _upload(conn, points_ne)
    ack = _command(conn, 511, 33, rate_interval_us)
    if ack is None or ack.result != 0:
        raise RuntimeError(f"SET_MESSAGE_INTERVAL refused: {ack}")
    for force in (0, 21196, 21196):
        ack = _command(conn, 400, 1, force)
        if ack is not None and ack.result == 0:
            break
        time.sleep(1.0)
    else:
        raise RuntimeError("arming refused")
    for _ in range(10):
        ack = _command(conn, 176, 1, 10)
        if ack is not None and ack.result == 0:
            break
        time.sleep(1.0)
    else:
        raise RuntimeError("mode AUTO refused")
    t0 = None
    t, north, east = [], [], []
    complete_ms = None
    deadline = time.monotonic() + timeout_s
    last_hb = 0.0
    lat0, lon0 = HOME[0] * 1e7, HOME[1] * 1e7
    while time.monotonic() < deadline:
        if time.monotonic() - last_hb > 0.5:
            conn.mav.heartbeat_send(6, 8, 0, 0, 0)
            last_hb = time.monotonic()
        msg = conn.recv_match(type=["GLOBAL_POSITION_INT", "STATUSTEXT"], blocking=True, timeout=0.2)
        if msg is None or msg.get_srcSystem() != 1:
            continue
        if msg.get_type() == "STATUSTEXT":
            if msg.text.startswith("Mission Complete") and t:
                complete_ms = t[-1]
            continue
        if t0 is None:
            t0 = msg.time_boot_ms
        n, e = geo.offset_ne_m(lat0, lon0, msg.lat, msg.lon)
        t.append(msg.time_boot_ms)
        north.append(round(n, 3))
        east.append(round(e, 3))
        if complete_ms is not None and msg.time_boot_ms - complete_ms > 3000:
            break
    times = [(ms - t0) / 1000.0 for ms in t]
    mission_s = None if complete_ms is None else (complete_ms - t0) / 1000.0
    return Track(times, north, east, mission_s)


def run_sitl(sitl_dir: Path, config: Config, points_ne, *, instance: int, speedup: float,
             attempts: int = 3) -> Track:
    """One run on a fresh SITL instance; a lost connection (SITL booting) is retried on a new one."""
    for attempt in range(attempts):
        try:
            return _run_sitl_once(sitl_dir, config, points_ne, instance=instance, speedup=speedup)
        except (OSError, ConnectionError) as exc:
            if attempt == attempts - 1:
                raise
            print(f"  SITL connection lost ({exc}); again", file=sys.stderr)
            time.sleep(2.0)
    raise AssertionError("unreachable")


def _run_sitl_once(sitl_dir: Path, config: Config, points_ne, *, instance: int, speedup: float) -> Track:
    env = dict(os.environ, MODEL="rover" if config.frame == "car" else "rover-skid", SPEEDUP=str(speedup))
    home = f"{HOME[0]},{HOME[1]},{HOME[2]},0"
    out = subprocess.run([str(sitl_dir / "run_rover_sitl.sh"), str(instance), home, "1"], env=env,
                         capture_output=True, text=True, check=True)
    pid = int(out.stdout.strip().splitlines()[-1])
    conn = None
    try:
        url = f"tcp:127.0.0.1:{5760 + 10 * instance}"
        for _ in range(50):
            try:
                conn = mavutil.mavlink_connection(url, source_system=255, source_component=190,
                                                  dialect="ardupilotmega", autoreconnect=False)
                break
            except OSError:
                time.sleep(0.2)
        if conn is None:
            raise RuntimeError(f"cannot connect to SITL at {url}")
        _wait_sitl_ready(conn, 120.0)
        return _drive(conn, config, points_ne, rate_interval_us=100_000, timeout_s=240.0 / speedup + 30)
    finally:
        if conn is not None:
            conn.close()
        os.kill(pid, 15)
        for _ in range(50):
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            os.kill(pid, 9)


def run_mock(config: Config, points_ne, *, time_scale: float) -> Track:
    spec = RoverSpec(sysid=1, home_lat_deg=HOME[0], home_lon_deg=HOME[1], home_alt_m=HOME[2],
                     frame=config.frame, time_scale=time_scale)
    with MockFleet.spawn([spec]) as fleet:
        conn = mavutil.mavlink_connection(fleet.rovers[0].url, source_system=255, source_component=190,
                                          dialect="ardupilotmega")
        try:
            conn.mav.heartbeat_send(6, 8, 0, 0, 0)
            _recv(conn, "HEARTBEAT", 3.0)
            # the mock's stream intervals are wall-clock: 10 Hz of simulated time
            return _drive(conn, config, points_ne, rate_interval_us=100_000 / time_scale,
                          timeout_s=240.0 / time_scale + 10)
        finally:
            conn.close()


# -------------------------------------------------------------------- figures
def track_rms_m(a: Track, b: Track) -> float:
    """Symmetric nearest-point RMS: each point of one track to the other's polyline, both ways."""
    from tests.sitl.drive import distance_to_polyline

    pa, pb = list(zip(a.north_m, a.east_m)), list(zip(b.north_m, b.east_m))
    d = [*distance_to_polyline(pa, pb), *distance_to_polyline(pb, pa)]
    return math.sqrt(sum(x * x for x in d) / len(d))


def driven_m(track: Track) -> float:
    return sum(math.hypot(track.north_m[i + 1] - track.north_m[i], track.east_m[i + 1] - track.east_m[i])
               for i in range(len(track.t_s) - 1))


def plot(results: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    missions = [m for m in MISSIONS if any(k.startswith(m + "/") for k in results)]
    configs = [c for c in CONFIGS if any(k.endswith("/" + c.name) for k in results)]
    fig, axes = plt.subplots(len(missions), len(configs), figsize=(4 * len(configs), 4 * len(missions)),
                             squeeze=False)
    for i, mission in enumerate(missions):
        for j, config in enumerate(configs):
            ax = axes[i][j]
            key = f"{mission}/{config.name}"
            if key not in results:
                ax.set_axis_off()
                continue
            sitl, mock = results[key]["sitl"], results[key]["mock"]
            plan = [(0.0, 0.0)] + _nav(MISSIONS[mission])
            ax.plot([p[1] for p in plan], [p[0] for p in plan], "k:", lw=1, label="mission")
            ax.plot(sitl.east_m, sitl.north_m, "-", color="tab:blue", lw=1.5, label="SITL")
            ax.plot(mock.east_m, mock.north_m, "--", color="tab:orange", lw=1.5, label="mock")
            ax.set_title(f"{key}: RMS {results[key]['rms_m']:.2f} m", fontsize=9)
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
            if i == 0 and j == 0:
                ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sitl", type=Path, help="directory holding run_rover_sitl.sh")
    ap.add_argument("--instance", type=int, default=20)
    ap.add_argument("--speedup", type=float, default=5.0)
    ap.add_argument("--time-scale", type=float, default=5.0, help="mock time scale")
    ap.add_argument("--save-sitl", type=Path)
    ap.add_argument("--load-sitl", type=Path)
    ap.add_argument("--plot", type=Path)
    ap.add_argument("--only", help="run only keys containing this text, e.g. square/car")
    ap.add_argument("--sitl-only", action="store_true", help="record SITL tracks only (with --save-sitl)")
    args = ap.parse_args(argv)
    if args.load_sitl is None and args.sitl is None:
        ap.error("--sitl DIR or --load-sitl FILE is needed")
    loaded = {}
    if args.load_sitl is not None:
        loaded = {k: Track(**v) for k, v in json.loads(args.load_sitl.read_text()).items()}
    results = {}
    for mission, points in MISSIONS.items():
        for config in CONFIGS:
            key = f"{mission}/{config.name}"
            if args.only and args.only not in key:
                continue
            if key in loaded:
                sitl = loaded[key]
            elif args.sitl is not None:
                sitl = run_sitl(args.sitl, config, points, instance=args.instance, speedup=args.speedup)
            else:
                continue
            if args.sitl_only:
                results[key] = {"sitl": sitl, "mock": sitl, "rms_m": 0.0}
                print(f"{key:24s} SITL time {_fmt(sitl.mission_s)} driven {driven_m(sitl):.1f} m", flush=True)
                if args.save_sitl is not None:
                    args.save_sitl.write_text(json.dumps({k: asdict(v["sitl"]) for k, v in results.items()}))
                continue
            mock = run_mock(config, points, time_scale=args.time_scale)
            results[key] = {"sitl": sitl, "mock": mock, "rms_m": track_rms_m(sitl, mock)}
            print(f"{key:24s} RMS {results[key]['rms_m']:.2f} m | time SITL {_fmt(sitl.mission_s)} mock "
                  f"{_fmt(mock.mission_s)} | driven SITL {driven_m(sitl):.1f} m mock {driven_m(mock):.1f} m",
                  flush=True)
            if args.save_sitl is not None:
                saved = {k: asdict(v["sitl"]) for k, v in results.items()}
                args.save_sitl.write_text(json.dumps(saved))
    print()
    print("| mission / config | RMS (m) | mission time SITL / mock (s) | driven SITL / mock (m) |")
    print("|---|---|---|---|")
    for key, r in results.items():
        print(f"| {key} | {r['rms_m']:.2f} | {_fmt(r['sitl'].mission_s)} / {_fmt(r['mock'].mission_s)} | "
              f"{driven_m(r['sitl']):.1f} / {driven_m(r['mock']):.1f} |")
    if args.plot is not None and results:
        plot(results, args.plot)
    return 0


def _fmt(x: float | None) -> str:
    return "never" if x is None else f"{x:.1f}"


if __name__ == "__main__":
    sys.exit(main())
