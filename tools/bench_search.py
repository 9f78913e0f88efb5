"""Benchmark: the default method's search speed at a fixed amount of work, and a fingerprint of its plans.

Plans each instance with ``iterations=N`` (no time limit, seed fixed), so the work is the same
on any machine and for any commit; reports the wall time (median of ``--repeats``), a SHA-1
of every waypoint of every plan and one of the surveillance points alone (the stops the search
chose, in order; the waypoints also depend on the grid paths and their taut pulling). Two
commits whose search makes the same decisions print the same stops, so a speed-up that changes
no plan shows as the same hashes in less time:

    python tools/bench_search.py                       # 3 instances x 600 iterations
    python tools/bench_search.py --iterations 150 --repeats 1

The first run after a change of a module with kernels (``mtusp/kernels.py``, ``repairkernels.py``, ``distances.py``,
``grid.py``, ``visibility.py``, ``swept.py``) also compiles them; it is a warm-up here and not timed.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import mtusp  # noqa: E402
from tools import instances  # noqa: E402

DEFAULT = ("random-32-s1", "random-64-64-20", "office-48x64-s3")


def run(names: list[str], iterations: int, seed: int) -> tuple[str, float]:
    """Plan every instance; (fingerprints of all waypoints and of the stops, seconds)."""
    loaded = [instances.load(n) for n in names]
    t0 = time.perf_counter()
    out, stops = [], []
    for inst in loaded:
        res = mtusp.plan(inst.area, inst.starts, inst.sensor_range_m, time_limit_s=None, iterations=iterations,
                         seed=seed)
        out.append([[list(map(float, w)) for w in v.waypoints] for v in res.plan.vehicles])
        stops.append([[list(map(float, v.waypoints[i])) for i in v.surveillance] for v in res.plan.vehicles])
    secs = time.perf_counter() - t0
    sha = [hashlib.sha1(json.dumps(x).encode()).hexdigest() for x in (out, stops)]
    return f"{sha[0]}, stops {sha[1]}", secs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--instances", default=",".join(DEFAULT), help="comma-separated (tools/instances.py)")
    ap.add_argument("--iterations", type=int, default=600, help="large-neighbourhood steps per plan (default 600)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3, help="timed runs after one warm-up (default 3)")
    args = ap.parse_args(argv)
    names = args.instances.split(",")
    unknown = [n for n in names if n not in instances.SPECS]
    if unknown:
        ap.error(f"unknown instance {', '.join(unknown)} (known: {', '.join(instances.SPECS)})")
    if args.iterations < 0 or args.repeats < 1:
        ap.error("--iterations must be >= 0 and --repeats >= 1")
    run(names[:1], 0, args.seed)  # warm-up: imports, compiled kernels
    times, prints = [], set()
    for _ in range(args.repeats):
        digest, secs = run(names, args.iterations, args.seed)
        times.append(secs)
        prints.add(digest)
    if len(prints) != 1:
        print(f"the plans differ between repeats: {sorted(prints)}", file=sys.stderr)
        return 1
    print(f"{', '.join(names)}: {args.iterations} iterations, seed {args.seed}: median {statistics.median(times):.2f} s "
          f"of {args.repeats} ({', '.join(f'{t:.2f}' for t in times)}); plans {prints.pop()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
