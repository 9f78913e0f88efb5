"""Benchmark: the fleet loop's speed targets (issue 5).

Protocol:

1. **Replan latency** (``replan``). ``random-64-64-20`` (64 x 64), 4 mock rovers
   (subprocesses, MAVLink over UDP), one bridge process each, the coordinator here.
   After the first plan is uploaded and the rovers drive (time scale 10), one rover (a
   different one each round) is SIGKILLed (autopilot and bridge) ``--kill-after`` seconds
   later. Measured: from the moment the coordinator declares it lost to the moment every
   survivor has replied that its new mission is uploaded and verified (and started),
   split into planning and assignment. Target < 1.5 s. ``--rounds`` rounds, median.
2. **Detection** (``detect``). ``random-32-32-10``, 3 rovers. One rover is SIGKILLed
   (autopilot and bridge) and, later, another SIGSTOPped; measured from the signal to the
   coordinator's loss declaration. Targets: killed < 100 ms, hung < 2.5 s (lease 1 s).
3. **Throughput** (``throughput``). The coordinator (this process, pinned to one core
   with ``sched_setaffinity``) with 20 vehicles; a second process holds 20 liveliness
   tokens, answers their mission queries and publishes 20 status streams at 5 Hz
   (positions walking the map's free cells, so the seen tracker works on every one).
   For ``--seconds`` after the missions are assigned: statuses received vs sent, the
   coordinator process's CPU time (all threads) as a fraction of one core, and the
   age of each status when the coordinator handled it (median and 99th percentile).
   The walk covers the map fast, after which folding a position is cheap; so the worst
   case is measured too: one position folded into an empty seen mask (median of 200),
   times 20 x 5 per second, as a fraction of one core.

Run: ``python tools/bench_fleet.py all`` (about 2 minutes), or one of the parts.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("MAVLINK20", "1")

import numpy as np  # noqa: E402

import mtusp  # noqa: E402
from fleet.coordinator import Coordinator, CoordinatorConfig  # noqa: E402
from fleet.events import AssignmentHeld, Replanned, VehicleLost  # noqa: E402
from mtusp.app.demo import depot_starts  # noqa: E402
from mtusp.app.launch import Survey  # noqa: E402
from fleet.childenv import child_env  # noqa: E402
from fleet.scenario import VehicleEntry  # noqa: E402
from fleet.zconfig import ZenohSettings, loopback_endpoint  # noqa: E402
from mission_io.geodesy import GeoFrame  # noqa: E402

FRAME = GeoFrame(47.397742, 8.545594, 488.0)


def _survey(map_name, count, tmp, speed=2.0, scale=10.0, **cfg):
    from fleet.mock import MockFleet, RoverSpec

    area = mtusp.read_map(mtusp.bundled_map(map_name))
    specs = []
    for i, (x, y) in enumerate(depot_starts(area, count)):
        lat, lon, alt = FRAME.to_wgs84(x, y)
        specs.append(RoverSpec(sysid=i + 1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                               speed_m_s=speed, time_scale=scale))
    mocks = MockFleet.spawn(specs, transport="udp")
    ids = [f"ugv{i + 1}" for i in range(count)]
    vehicles = [VehicleEntry(v, r.url, r.sysid) for v, r in zip(ids, mocks.rovers)]
    settings = dict(sensor_range_m=10.0, plan_seconds=3.0, replan_seconds=0.3, seed=1, run_timeout_s=60.0)
    settings.update(cfg)
    survey = Survey(area, FRAME, vehicles, CoordinatorConfig(**settings), tmp, mcap=False)
    return survey, mocks, dict(zip(ids, mocks.rovers))


def _kill(survey, rovers, v, sig):
    survey.bridges[v].popen.send_signal(sig)
    if sig == signal.SIGSTOP:
        rovers[v].hang()
    else:
        rovers[v]._proc.popen.send_signal(signal.SIGKILL)


def _run(survey, mocks, on_event):
    """``survey.run()`` with ``on_event`` on its bus; afterwards the survey closed and the mock rovers
    resumed (a hung one too) and closed."""
    try:
        survey.coordinator.bus.subscribe(on_event)
        survey.start_bridges()
        return survey.run()
    finally:
        survey.close()
        for r in mocks.rovers:
            r.resume()
        mocks.close()


def bench_replan(rounds: int, kill_after: float, tmp: Path) -> dict:
    lat, plan_s, assign_s = [], [], []
    for k in range(rounds):
        victim = f"ugv{k % 4 + 1}"
        survey, mocks, rovers = _survey("random-64-64-20", 4, tmp / f"replan{k}")

        def on_event(ev, survey=survey, rovers=rovers, victim=victim):
            if isinstance(ev, AssignmentHeld) and ev.vehicle == victim and ev.version == 1:
                threading.Timer(kill_after, _kill, (survey, rovers, victim, signal.SIGKILL)).start()
            if isinstance(ev, Replanned):
                survey.coordinator.stop()
        result = _run(survey, mocks, on_event)
        if not result.replans:
            print(f"  round {k}: no replan ({result.outcome})")
            continue
        r = result.replans[0]
        lat.append(r.latency_s)
        plan_s.append(r.plan_seconds)
        assign_s.append((r.held_ns - r.started_ns) / 1e9 - r.plan_seconds)
        print(f"  round {k}: lost {victim}; survivors hold new missions {r.latency_s * 1e3:.0f} ms after "
              f"(planning {r.plan_seconds * 1e3:.0f} ms, {r.unseen_cells} cells unseen)")
    return {"latency_s": lat, "median_latency_s": statistics.median(lat) if lat else None,
            "median_plan_s": statistics.median(plan_s) if plan_s else None,
            "median_assign_s": statistics.median(assign_s) if assign_s else None}


def bench_detect(rounds: int, tmp: Path) -> dict:
    killed, hung = [], []
    for k in range(rounds):
        survey, mocks, rovers = _survey("random-32-32-10", 3, tmp / f"detect{k}", plan_seconds=1.0,
                                        scale=3.0)
        marks = {}

        def act(v, sig, survey=survey, rovers=rovers, marks=marks):
            marks[v] = time.monotonic_ns()
            _kill(survey, rovers, v, sig)

        def on_event(ev, survey=survey, marks=marks):
            if isinstance(ev, AssignmentHeld) and ev.version == 1 and ev.vehicle == "ugv2":
                threading.Timer(0.5, act, ("ugv2", signal.SIGKILL)).start()
                threading.Timer(2.0, act, ("ugv3", signal.SIGSTOP)).start()
            if isinstance(ev, VehicleLost) and ev.vehicle == "ugv3":
                threading.Timer(0.5, survey.coordinator.stop).start()
        result = _run(survey, mocks, on_event)
        for loss in result.losses:
            dt = (loss.detected_ns - marks[loss.vehicle]) / 1e9
            (killed if loss.vehicle == "ugv2" else hung).append(dt)
            print(f"  round {k}: {loss.vehicle} {'killed' if loss.vehicle == 'ugv2' else 'hung'}, "
                  f"declared lost by {loss.cause} after {dt * 1e3:.1f} ms")
    return {"killed_s": killed, "hung_s": hung,
            "median_killed_s": statistics.median(killed) if killed else None,
            "median_hung_s": statistics.median(hung) if hung else None}


PUBLISHER = r"""
import json, sys, time, threading
import numpy as np
sys.path.insert(0, sys.argv[1])
import mtusp
from fleet import keys
from fleet.records import VehicleStatus, AssignmentReply, Assignment
from fleet.zconfig import ZenohSettings, open_session
endpoint, count, hz, seconds = sys.argv[2], int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
area = mtusp.read_map(mtusp.bundled_map("random-64-64-20"))
rr, cc = np.nonzero(area.free)
xs, ys = area.cell_center(rr, cc)
rng = np.random.default_rng(1)
s = open_session(ZenohSettings(connect=(endpoint,)))
ids = [f"ugv{i + 1}" for i in range(count)]
toks = [s.liveliness().declare_token(keys.alive(v)) for v in ids]
def answer(q):
    a = Assignment.from_json(q.payload.to_bytes())
    q.reply(q.key_expr, AssignmentReply(a.vehicle, a.plan_version, True, items=len(a.waypoints_xy)).to_json())
qs = [s.declare_queryable(keys.mission(v), answer) for v in ids]
pubs = [s.declare_publisher(keys.status(v)) for v in ids]
pos = [int(k) for k in rng.integers(0, len(xs), count)]
print("ready", flush=True)
sent = 0
t0 = time.monotonic()
tick = 0
while time.monotonic() - t0 < seconds:
    for i, v in enumerate(ids):
        pos[i] = int(np.clip(pos[i] + rng.integers(-40, 41), 0, len(xs) - 1))
        now = time.time_ns()
        st = VehicleStatus(v, i + 1, now, 47.0, 8.0, 0.0, float(xs[pos[i]]), float(ys[pos[i]]), mode="AUTO",
                           armed=True, plan_version=1, last_heartbeat_ns=now, heartbeat_fresh=True)
        pubs[i].put(st.to_json())
        sent += 1
    tick += 1
    time.sleep(max(0.0, t0 + tick / hz - time.monotonic()))
print(json.dumps({"sent": sent}), flush=True)
time.sleep(0.5)
s.close()
"""


def bench_throughput(count: int, hz: float, seconds: float) -> dict:
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        pinned = True
    except (AttributeError, OSError):
        pinned = False
    area = mtusp.read_map(mtusp.bundled_map("random-64-64-20"))
    endpoint = loopback_endpoint()
    ids = [f"ugv{i + 1}" for i in range(count)]
    cfg = CoordinatorConfig(sensor_range_m=10.0, plan_seconds=2.0, replan_seconds=0.3, seed=1,
                            run_timeout_s=seconds + 60, status_timeout_s=5.0, max_topups=0)
    ages: list[int] = []
    handled = [0]
    coord = Coordinator(area, ids, cfg, ZenohSettings(listen=(endpoint,)))
    orig = coord._on_status

    def timed(status, received_ns):
        orig(status, received_ns)
        ages.append(time.time_ns() - status.time_ns)
        handled[0] += 1
    coord.link._on_status = timed  # the link hands every decoded status to this callback
    window = {}

    def on_event(ev):
        if isinstance(ev, AssignmentHeld) and "cpu0" not in window:
            window["cpu0"], window["t0"], window["n0"] = time.process_time(), time.monotonic(), handled[0]
            window["a0"] = len(ages)
            threading.Timer(seconds, coord.stop).start()
    coord.bus.subscribe(on_event)
    coord.open()
    pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(Path(__file__).resolve().parents[1]), endpoint,
                            str(count), str(hz), str(seconds + 30)], stdout=subprocess.PIPE, text=True,
                           env=child_env())
    try:
        pub.stdout.readline()
        result = coord.run()
        cpu = time.process_time() - window["cpu0"]
        wall = time.monotonic() - window["t0"]
        got = handled[0] - window["n0"]
        win_ages = np.asarray(ages[window["a0"]:], dtype=float) / 1e6
    finally:
        coord.close()
        pub.kill()
        pub.wait()
    expected = count * hz * wall
    # Worst case for the seen tracker: every position folded into a still empty mask.
    from fleet.seen import SeenTracker

    rr, cc = np.nonzero(area.free)
    xs, ys = area.cell_center(rr, cc)
    pick = np.random.default_rng(2).integers(0, len(xs), 200)
    fold_ms = []
    for k in pick:
        tr = SeenTracker(area, 10.0, area.free)
        tr.add("v", float(xs[k]), float(ys[k]))
        t = time.perf_counter()
        tr.update()
        fold_ms.append((time.perf_counter() - t) * 1e3)
    fold = statistics.median(fold_ms)
    return {"fold_ms_empty_mask_median": fold, "fold_core_fraction_at_rate": fold * count * hz / 1e3,
            "pinned_one_core": pinned, "vehicles": count, "hz": hz, "window_s": wall,
            "received": got, "expected_about": expected, "cpu_fraction_of_one_core": cpu / wall,
            "age_ms_median": float(np.median(win_ages)) if len(win_ages) else None,
            "age_ms_p99": float(np.percentile(win_ages, 99)) if len(win_ages) else None,
            "coverage_at_end": result.coverage, "losses": [l.vehicle for l in result.losses]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("part", choices=("all", "replan", "detect", "throughput"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--kill-after", type=float, default=3.0, help="seconds after the first upload (replan part)")
    ap.add_argument("--seconds", type=float, default=10.0, help="throughput window")
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--hz", type=float, default=5.0)
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args(argv)
    import logging
    import tempfile

    logging.basicConfig(level=logging.WARNING)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.part in ("all", "detect"):
            print("detection (random-32-32-10, 3 rovers):")
            out["detect"] = d = bench_detect(args.rounds, tmp)
            print(f"  median killed {d['median_killed_s'] * 1e3:.1f} ms (target < 100 ms), "
                  f"hung {d['median_hung_s']:.2f} s (target < 2.5 s)")
        if args.part in ("all", "replan"):
            print("replan latency (random-64-64-20, 4 rovers):")
            out["replan"] = r = bench_replan(args.rounds, args.kill_after, tmp)
            print(f"  median {r['median_latency_s']:.3f} s (target < 1.5 s): planning {r['median_plan_s']:.3f} s, "
                  f"assigning {r['median_assign_s']:.3f} s")
        if args.part in ("all", "throughput"):
            # last: it pins this process to one core
            print(f"throughput ({args.count} vehicles at {args.hz:g} Hz, coordinator on one core):")
            out["throughput"] = t = bench_throughput(args.count, args.hz, args.seconds)
            print(f"  received {t['received']} of ~{t['expected_about']:.0f} statuses in {t['window_s']:.1f} s; "
                  f"coordinator CPU {100 * t['cpu_fraction_of_one_core']:.1f}% of one core; "
                  f"status age median {t['age_ms_median']:.1f} ms, p99 {t['age_ms_p99']:.1f} ms; "
                  f"coverage at the end {100 * t['coverage_at_end']:.1f}%")
            print(f"  worst case, a position folded into an empty seen mask: {t['fold_ms_empty_mask_median']:.2f} ms "
                  f"median, {100 * t['fold_core_fraction_at_rate']:.0f}% of one core at {args.count} x {args.hz:g} Hz")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
