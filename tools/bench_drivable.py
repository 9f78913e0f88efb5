"""Drivable paths on bundled maps: length and time of the skid and car shaping against the taut polylines.

    python tools/bench_drivable.py [--seconds 5]

For each case: plan with the taut polylines (seed 1), then shape every vehicle's path
for a skid rover (clearance 0.2 m) and a car (turning radius 0.9 m, 0.3 m on the small turtlebot3 world; clearance 0.2 m),
check what is driven, and print makespans, waypoint counts and shaping seconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import mtusp
from mtusp.drivable import check_driven, shape_path
from mtusp.vehicle import VehicleModel

CASES = (
    # name, robot radius (inflation), cell, range, starts, car turning radius
    ("random-32-32-10", 0.0, None, 8.0, [(0.5, 0.5), (1.5, 0.5)], 0.9),
    ("random-64-64-20", 0.0, None, 10.0, [(1.5, 0.5), (1.5, 1.5), (3.5, 0.5), (3.5, 1.5)], 0.9),
    ("turtlebot3_world", 0.1, 0.1, float("inf"), [(-2.0, -0.5), (-2.0, 0.5)], 0.3),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args()
    for name, radius, cell, rng, starts, turn in CASES:
        area = mtusp.read_map(mtusp.bundled_map(name))
        if radius:
            area = mtusp.inflate(area, radius)
        if cell:
            area = mtusp.coarsen(area, cell)
        t = time.monotonic()
        # clearance 0: the skid shaping leaves the taut polylines as they are
        res = mtusp.plan(area, starts, rng, time_limit_s=args.seconds, seed=1, vehicle=VehicleModel(clearance_m=0.0))
        t_plan = time.monotonic() - t
        taut = {v.id: v.waypoints for v in res.plan.vehicles}
        lens = [float(np.hypot(*np.diff(w, axis=0).T).sum()) for w in taut.values()]
        print(f"{name} ({area.shape[0]}x{area.shape[1]} cells of {area.resolution:g} m, R {rng:g}, "
              f"{len(starts)} vehicles): planned in {t_plan:.1f} s; taut makespan {max(lens):.1f} m, "
              f"{sum(len(w) for w in taut.values())} waypoints; {res.report.summary()}")
        for veh in (VehicleModel(steering="skid", clearance_m=0.2),
                    VehicleModel(steering="car", turn_radius_m=turn, clearance_m=0.2)):
            t = time.monotonic()
            out = {v.id: shape_path(area, v.waypoints, v.surveillance, veh) for v in res.plan.vehicles}
            dt = time.monotonic() - t
            rep = check_driven(area, {k: d.waypoints for k, d in out.items()}, veh,
                               {k: d.undrivable for k, d in out.items()})
            lens = [float(np.hypot(*np.diff(d.waypoints, axis=0).T).sum()) for d in out.values()]
            label = veh.steering + (f" r {veh.turn_radius_m:g} m" if veh.steering == "car" else "")
            print(f"  {label}: makespan {max(lens):.1f} m, {sum(len(d.waypoints) for d in out.values())} "
                  f"waypoints, shaped in {dt:.2f} s; {rep.summary()}; WP_RADIUS {rep.wp_radius_m:g} m")


if __name__ == "__main__":
    main()
