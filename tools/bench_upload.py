"""Benchmark: mission upload speed over MAVLink 2 to loopback mock rovers (issue 4).

Protocol:

1. **One rover.** A mock rover (fleet.mock, ArduPilot flavour, its own process, UDP on
   127.0.0.1) and one :class:`~mission_io.link.MavLink`, heartbeat already seen. A mission of
   exactly ``--items`` (100) items (home, DO_CHANGE_SPEED, waypoints) is uploaded
   ``--repeats`` (30) times without verification and ``--repeats`` times with it (read back
   and compared item by item). Time: ``upload_mission`` call, wall clock. Target: < 50 ms
   median without verification.
   Baseline in the same run: MAVSDK's own ``MissionRaw.upload_mission`` of the same items to a
   second mock rover of the same kind (MAVSDK does not verify), ``--repeats`` times.
2. **A fleet.** ``--rovers`` (20) mock rovers, one process and one link each, heartbeats
   seen. All rovers get a ``--items`` mission at once through ``upload_fleet`` (one thread
   per vehicle); ``--fleet-repeats`` (7) rounds without and with verification. Time: the
   whole ``upload_fleet`` call. Target: < 1 s median without verification.

Links are opened and heartbeats awaited before timing: that is connection set-up, not the
upload. Run: ``python tools/bench_upload.py`` (about 30 s; ``--quick`` for a smoke run).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("MAVLINK20", "1")

from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.upload_many import VehicleTarget, upload_fleet  # noqa: E402
from mission_io.items import Mission, Waypoint  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.protocol import upload_mission  # noqa: E402


# what the mock itself costs, not ArduPilot's ~20 ms an item pace (RoverSpec default)
UNPACED = dict(upload_item_interval_ms=0.0)

def mission(vid: str, items: int, k: int = 0) -> Mission:
    n = items - 2  # home + DO_CHANGE_SPEED
    wps = [Waypoint(47.0 + 1e-5 * i + 1e-3 * k, 8.0 + 1e-5 * (i % 10), 0.0, 2.0 if i == 0 else None)
           for i in range(n)]
    m = Mission.from_waypoints(vid, wps, "ardupilot")
    assert len(m.items) == items, len(m.items)
    return m


def ms(values: list[float]) -> str:
    return (f"median {statistics.median(values):7.2f} ms  min {min(values):7.2f}  max {max(values):7.2f}"
            f"  (n={len(values)})")


def bench_mavsdk(url: str, m: Mission, repeats: int) -> list[float]:
    import mavsdk
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionItem, MissionRaw

    mavsdk.log_subscribe(lambda *a: True)
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        sdk.add_any_connection(url)
        system = sdk.first_autopilot(10.0)
        if system is None:
            raise RuntimeError("MAVSDK saw no autopilot")
        raw = MissionRaw(system)
        items = [MissionItem(i.seq, i.frame, i.command, 1 if i.seq == 0 else 0, i.autocontinue, i.param1,
                             i.param2, i.param3, i.param4, i.x, i.y, i.z, 0) for i in m.items]
        raw.upload_mission(items)  # warm-up
        out = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            raw.upload_mission(items)
            out.append((time.perf_counter() - t0) * 1e3)
        return out
    finally:
        sdk.destroy()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--items", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--rovers", type=int, default=20)
    ap.add_argument("--fleet-repeats", type=int, default=7)
    ap.add_argument("--no-mavsdk", action="store_true", help="skip the MAVSDK baseline")
    ap.add_argument("--quick", action="store_true", help="few repeats, 5 rovers")
    args = ap.parse_args(argv)
    if args.quick:
        args.repeats, args.rovers, args.fleet_repeats = 5, 5, 2

    print(f"# bench_upload: {args.items} items; python {sys.version.split()[0]}; {os.cpu_count()} CPUs")
    m = mission("ugv1", args.items)
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=47.0, home_lon_deg=8.0, **UNPACED),
                          RoverSpec(sysid=2, home_lat_deg=47.0, home_lon_deg=8.0, **UNPACED)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, 10.0)
            upload_mission(link, 1, m, verify=False)  # warm-up
            plain, verified = [], []
            for _ in range(args.repeats):
                plain.append(upload_mission(link, 1, m, verify=False).duration_ns / 1e6)
            for _ in range(args.repeats):
                verified.append(upload_mission(link, 1, m, verify=True).duration_ns / 1e6)
        print(f"one rover, upload          : {ms(plain)}   target < 50 ms")
        print(f"one rover, upload + verify : {ms(verified)}")
        if not args.no_mavsdk:
            base = bench_mavsdk(fleet.rovers[1].mavsdk_url, m, args.repeats)
            print(f"one rover, MAVSDK upload   : {ms(base)}   (baseline, no verify)")
            print(f"ratio ours/MAVSDK (median) : {statistics.median(plain) / statistics.median(base):.2f}")

    specs = [RoverSpec(sysid=s, home_lat_deg=47.0, home_lon_deg=8.0, **UNPACED) for s in range(1, args.rovers + 1)]
    t0 = time.perf_counter()
    with MockFleet.spawn(specs) as fleet:
        spawn_s = time.perf_counter() - t0
        targets = [VehicleTarget(f"ugv{r.sysid}", r.url, r.sysid) for r in fleet.rovers]
        missions = {t.vehicle_id: mission(t.vehicle_id, args.items, k) for k, t in enumerate(targets)}
        links = {t.url: MavLink(t.url) for t in targets}
        try:
            for t in targets:
                links[t.url].wait_heartbeat(t.sysid, 10.0)
            results = {}
            for verify in (False, True):
                times = []
                for _ in range(args.fleet_repeats):
                    t1 = time.perf_counter()
                    out = upload_fleet(missions, targets, links=links, verify=verify)
                    times.append((time.perf_counter() - t1) * 1e3)
                    bad = [v for v, o in out.items() if not o.ok]
                    if bad:
                        raise RuntimeError(f"fleet upload failed on {bad}: {out[bad[0]].error}")
                results[verify] = times
        finally:
            for link in links.values():
                link.close()
    print(f"{args.rovers} rovers x {args.items} items (spawned in {spawn_s:.1f} s):")
    print(f"  concurrent upload          : {ms(results[False])}   target < 1000 ms")
    print(f"  concurrent upload + verify : {ms(results[True])}")
    one = statistics.median(plain)
    print(f"  ratio fleet / (rovers x one-rover median): "
          f"{statistics.median(results[False]) / (args.rovers * one):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
