"""What the view margin costs and buys: plans with and without it on the benchmark instances.

For each instance (``tools/instances.py``) the planner runs twice with the same seed and budget:
``VehicleModel()`` (view margin 0: the paper's problem, what ``mtusp.plan()`` does without a
vehicle) and ``rover_model()`` (the waypoint radius the upload sets, 0.25 m by default: what
``mtusp plan`` and scenarios do). Printed per instance: both makespans and their ratio, and for
each plan how many target cells are left unseen, on average over ``--drives`` simulated drives,
when every surveillance point is reached 0.25 m off in a random direction (the rover takes a
waypoint as reached within its acceptance radius), and in how many drives any was missed.

Run: ``python tools/bench_view_margin.py [--seconds 5] [--drives 20] [--only NAME ...]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import mtusp  # noqa: E402
from mtusp.vehicle import VehicleModel, rover_model  # noqa: E402
from tools import instances  # noqa: E402

OFFSET_M = 0.25


def missed(result, drives: int, rng: np.random.Generator) -> tuple[float, int]:
    """Mean unseen target cells over ``drives`` offset drives, and the drives that missed any."""
    area, targets, plan = result.area, result.targets, result.plan
    counts = []
    for _ in range(drives):
        pts = []
        for v in plan.vehicles:
            w = np.asarray(v.waypoints, dtype=float).copy()
            k = np.asarray(v.surveillance, dtype=int)
            a = rng.uniform(0.0, 2 * math.pi, len(k))
            w[k] += OFFSET_M * np.c_[np.cos(a), np.sin(a)]
            pts.append(w)
        seen = mtusp.seen_mask(area, np.vstack(pts), plan.sensor_range_m)
        counts.append(int((targets & ~seen).sum()))
    return statistics.fmean(counts), sum(c > 0 for c in counts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--drives", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", nargs="*", default=None, help="instance names (default: all)")
    args = ap.parse_args(argv)
    names = args.only or list(instances.SPECS)
    ratios = []
    print(f"{'instance':18} {'margin 0 (m)':>12} {'margin (m)':>11} {'ratio':>6}  "
          f"{'unseen/drive 0':>14} {'drives short 0':>14}  {'unseen/drive':>12} {'drives short':>12}")
    for name in names:
        inst = instances.load(name)
        rows = []
        for model in (VehicleModel(), rover_model()):
            res = mtusp.plan(inst.area, inst.starts, inst.sensor_range_m, time_limit_s=args.seconds,
                             seed=args.seed, vehicle=model)
            mean, short = missed(res, args.drives, np.random.default_rng(args.seed))
            rows.append((res.plan.makespan_m, mean, short, res.report.ok))
        (m0, u0, s0, ok0), (m1, u1, s1, ok1) = rows
        ratios.append(m1 / m0)
        print(f"{name:18} {m0:12.1f} {m1:11.1f} {m1 / m0:6.3f}  {u0:14.2f} {s0:>11}/{args.drives}  "
              f"{u1:12.2f} {s1:>9}/{args.drives}" + ("" if ok0 and ok1 else "  (a plan failed its check)"))
    print(f"geometric mean of the makespan ratios: {math.exp(statistics.fmean(map(math.log, ratios))):.3f} "
          f"(worst {max(ratios):.3f}); {args.seconds:g} s a plan, seed {args.seed}, offset {OFFSET_M} m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
