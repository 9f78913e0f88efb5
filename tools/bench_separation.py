"""What planned separation costs and keeps: plans with and without deconfliction, clustered starts.

For each map, fleet size and seed the planner runs once without a separation (``mtusp.plan``,
``--seconds`` budget, robot radius 0.3 m, the rovers parked side by side 1 m apart), then the
separation stage runs on that plan (first legs bent off the other rovers' places,
:func:`mtusp.departures.clear_departures`, then :func:`mtusp.deconflict.deconflict`: what
``mtusp plan --separation 0.3`` does after shaping the paths). Printed per case: the makespan
in seconds without and with the holds and their ratio, the holds and seconds held, the least
gap between bodies as timed and within the +-20 % window before and after, whether the
separation is kept, and how long the stage took. Last, the median ratio and the worst gaps.

Maps: bundled ones (``random-32-32-10``, ``random-64-64-20``, ``Berlin_1_256``) with the rovers on
the adjacent free cells nearest the lower-left corner (``tools/instances.py``), and warehouses
(``tools/instances.warehouse``: one-lane aisles between racks) with the rovers in the parking strip.

Then ``--budget`` (10 s): ``mtusp.plan`` with the separation on Berlin_1_256 (8 rovers) and
warehouse-60x100 (10), the stage inside the budget: the whole time, the stage's, the verdict.

Run: ``python tools/bench_separation.py [--seconds 2] [--seeds 1 2] [--only NAME ...] [--sizes 3 6 10]
[--budget 10] [--against REV]`` (``--against``: every plan also deconflicted by that git revision's stage).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import mtusp  # noqa: E402
from mtusp.deconflict import deconflict  # noqa: E402
from mtusp.departures import clear_departures  # noqa: E402
from mtusp.separation import check_separation  # noqa: E402
from mtusp.timing import timed_plan  # noqa: E402
from mtusp.vehicle import rover_model  # noqa: E402
from tools import instances  # noqa: E402

RADIUS_M = 0.3
SEPARATION_M = 0.3


def _bundled(name: str, range_m: float):
    def build(n: int):
        area = mtusp.inflate(mtusp.read_map(mtusp.bundled_map(name)), RADIUS_M)
        return area, instances.corner_starts(area, n), range_m
    return build


def _warehouse(width_m: float, height_m: float, range_m: float):
    def build(n: int):
        area = mtusp.inflate(instances.warehouse(width_m, height_m), RADIUS_M)
        return area, instances.depot_starts(area, n), range_m
    return build


MAPS = {
    "random-32-32-10": _bundled("random-32-32-10", 8.0),
    "random-64-64-20": _bundled("random-64-64-20", 10.0),
    "warehouse-30x50": _warehouse(30, 50, 8.0),
    "warehouse-60x100": _warehouse(60, 100, 10.0),
    "Berlin_1_256": _bundled("Berlin_1_256", 25.0),
}


def deconflict_of(rev: str):
    """``mtusp.deconflict.deconflict`` as it was at git revision ``rev`` (the same plans deconflicted by
    another version of the stage, in the same run)."""
    import importlib.util
    import subprocess
    import tempfile

    text = subprocess.run(["git", "show", f"{rev}:mtusp/deconflict.py"], capture_output=True, text=True, check=True,
                          cwd=Path(__file__).resolve().parents[1]).stdout
    path = Path(tempfile.mkdtemp()) / "deconflict_at_rev.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("deconflict_at_rev", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module.deconflict


def run_case(name: str, n: int, seed: int, seconds: float, against=None) -> dict:
    """One plan without separation, then its deconfliction (and ``against``'s, another version of it);
    the figures of both."""
    area, starts, range_m = MAPS[name](n)
    res = mtusp.plan(area, starts, range_m, time_limit_s=seconds, seed=seed,
                     vehicle=rover_model(robot_radius_m=RADIUS_M))
    before = check_separation(timed_plan(res.plan, separation_m=SEPARATION_M))
    t0 = time.perf_counter()
    bent = dataclasses.replace(res.plan, vehicles=clear_departures(area, res.plan.vehicles, res.plan.vehicle,
                                                                   SEPARATION_M))
    dec = deconflict(bent, SEPARATION_M, baseline_s=timed_plan(res.plan).makespan_s)
    took = time.perf_counter() - t0
    after = dec.report
    other = None if against is None else against(bent, SEPARATION_M, baseline_s=timed_plan(res.plan).makespan_s)
    return {"map": name, "n": n, "seed": seed, "without_s": dec.makespan_s_without, "with_s": dec.makespan_s_with,
            "ratio": dec.makespan_s_with / dec.makespan_s_without if dec.makespan_s_without else 1.0,
            "holds": after.holds, "held_s": after.held_s, "gap_before": before.least_gap_m,
            "gap_w_before": before.least_gap_window_m, "gap_after": after.least_gap_m,
            "gap_w_after": after.least_gap_window_m, "kept": after.ok, "orders": dec.orders_tried, "took_s": took,
            "rev_ratio": None if other is None else other.makespan_s_with / other.makespan_s_without,
            "rev_kept": None if other is None else other.report.ok}


def in_budget(name: str, n: int, seconds: float, seed: int = 1) -> str:
    """One ``mtusp.plan(..., separation_m=0.3)`` within ``seconds``: its time, the stage's, the verdict."""
    area, starts, range_m = MAPS[name](n)
    t0 = time.monotonic()
    res = mtusp.plan(area, starts, range_m, time_limit_s=seconds, seed=seed,
                     vehicle=rover_model(robot_radius_m=RADIUS_M), separation_m=SEPARATION_M)
    took = time.monotonic() - t0
    dec = res.plan.stats.extra["deconfliction"]
    return (f"{name} {n} rovers, plan(time_limit_s={seconds:g}, separation_m=0.3): {took:.2f} s in all, "
            f"deconfliction {dec['seconds']:.2f} s, makespan {dec['makespan_s_without']:.1f} -> "
            f"{dec['makespan_s_with']:.1f} s, {'kept' if res.report.separation.ok else 'NOT KEPT'}, "
            f"least gap {res.report.separation.least_gap_window_m:.2f} m within the window")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="planning budget per case (default 2)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--sizes", type=int, nargs="+", default=[3, 6, 10])
    ap.add_argument("--only", nargs="*", default=None, help=f"maps (default all: {', '.join(MAPS)})")
    ap.add_argument("--budget", type=float, default=10.0,
                    help="also plan Berlin_1_256 (8 rovers) and warehouse-60x100 (10) with the stage inside this "
                         "--seconds budget (0: not)")
    ap.add_argument("--against", metavar="REV", default=None,
                    help="also deconflict every plan with mtusp/deconflict.py of this git revision (ratio, kept)")
    args = ap.parse_args(argv)
    against = None if args.against is None else deconflict_of(args.against)
    rows = []
    print(f"{'map':17} {'n':>2} {'seed':>4} {'without s':>9} {'with s':>8} {'ratio':>6} {'holds':>5} "
          f"{'held s':>7}  {'gap before':>10} {'window':>7}  {'gap after':>9} {'window':>7} {'kept':>4} "
          f"{'orders':>6} {'stage s':>7}")
    for name in args.only or list(MAPS):
        for n in args.sizes:
            for seed in args.seeds:
                r = run_case(name, n, seed, args.seconds, against)
                rows.append(r)
                rev = "" if against is None else f"  {args.against}: {r['rev_ratio']:.3f} {'yes' if r['rev_kept'] else 'NO'}"
                print(f"{name:17} {n:2d} {seed:4d} {r['without_s']:9.1f} {r['with_s']:8.1f} {r['ratio']:6.3f} "
                      f"{r['holds']:5d} {r['held_s']:7.0f}  {r['gap_before']:10.2f} {r['gap_w_before']:7.2f}  "
                      f"{r['gap_after']:9.2f} {r['gap_w_after']:7.2f} {'yes' if r['kept'] else 'NO':>4} "
                      f"{r['orders']:6d} {r['took_s']:7.3f}{rev}", flush=True)
    kept = sum(r["kept"] for r in rows)
    print(f"median makespan ratio with/without {statistics.median(r['ratio'] for r in rows):.3f} "
          f"(max {max(r['ratio'] for r in rows):.3f}); separation kept in {kept}/{len(rows)}; least gap "
          f"within +-20 % before {min(r['gap_w_before'] for r in rows):.2f} m, after "
          f"{min(r['gap_w_after'] for r in rows):.2f} m; stage median {statistics.median(r['took_s'] for r in rows):.3f}"
          f" s, max {max(r['took_s'] for r in rows):.3f} s")
    if against is not None:
        print(f"{args.against}'s stage on the same plans: median makespan ratio "
              f"{statistics.median(r['rev_ratio'] for r in rows):.3f} (max {max(r['rev_ratio'] for r in rows):.3f}); "
              f"separation kept in {sum(r['rev_kept'] for r in rows)}/{len(rows)}")
    if args.budget > 0:
        for name, n in (("Berlin_1_256", 8), ("warehouse-60x100", 10)):
            print(in_budget(name, n, args.budget), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
