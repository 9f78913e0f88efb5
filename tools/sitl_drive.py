"""Drive one plan on a fresh ArduPilot Rover SITL instance and measure how closely it was followed.

The plan is uploaded exactly as a user does it (``mtusp upload --start``, which sets the
navigation parameters for the plan's vehicle block), optional ``--set NAME=VALUE`` parameters
are set after that (experiments: gains, radii), and every GLOBAL_POSITION_INT of the drive is
recorded on a second link. Printed as one JSON line (and written to ``PREFIX.json``, with the
picture ``PREFIX.png``): the share of reported positions inside an obstacle of the map as drawn
and of the map inflated by the plan's robot radius, the worst and 95th-percentile distance of
a reported position from the planned polyline, and the driven and planned lengths.

Run (the SITL is a test tool beside the project, see docs/sitl.md)::

    MTUSP_SITL_DIR=PATH/TO/SITL python tools/sitl_drive.py plan.json hall.yaml --model rover \\
        [--instance 50] [--speedup 10] [--set PSC_VEL_P=4] [--out-prefix drive]

The rover's home is the plan's first waypoint, facing its first leg; the map frame's origin is
placed so. ``--model rover`` is SITL's car, ``rover-skid`` its skid-steered rover.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
os.environ.setdefault("MAVLINK20", "1")

import mtusp  # noqa: E402
from tests.sitl.drive import (TrackRecorder, distance_to_polyline, heading_deg, length_m, origin_for,  # noqa: E402
                              save_drive_png, share_in_obstacles)
from tests.sitl.harness import DEFAULT_HOME, running_sitl, skip_reason  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("plan", type=Path, help="plan JSON (one vehicle is driven: the first)")
    ap.add_argument("map", type=Path, help="the map the plan was made on (ROS YAML or Moving AI)")
    ap.add_argument("--model", default="rover", choices=("rover", "rover-skid"))
    ap.add_argument("--instance", type=int, default=50, help="SITL instance (ports 5760+10N...)")
    ap.add_argument("--speedup", type=float, default=10.0)
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                    help="a parameter set after the upload's own (repeatable)")
    ap.add_argument("--out-prefix", default="sitl-drive")
    args = ap.parse_args(argv)
    reason = skip_reason()
    if reason is not None:
        print(f"sitl_drive: {reason}", file=sys.stderr)
        return 2
    plan = json.loads(args.plan.read_text())
    planned = np.asarray(plan["vehicles"][0]["waypoints"], dtype=float)
    robot_radius = float((plan.get("vehicle") or {}).get("robot_radius_m", 0.0))
    lat, lon, alt, _ = DEFAULT_HOME
    frame = origin_for(lat, lon, alt, (float(planned[0, 0]), float(planned[0, 1])))
    home = (lat, lon, alt, heading_deg(planned))
    from mtusp.app import main as mtusp_main

    with running_sitl(args.instance, model=args.model, speedup=args.speedup, home=home) as sitl:
        rec = TrackRecorder(sitl.urls[1], sitl.sysid, frame)
        try:
            code = mtusp_main(["upload", str(args.plan), "--origin", f"{frame.lat_deg!r},{frame.lon_deg!r},{alt}",
                               "--vehicle", f"ugv1={sitl.url}", "--start", "--timeout", "1",
                               "--heartbeat-timeout", "10"])
            if code != 0:
                print(f"sitl_drive: the upload failed (exit {code})", file=sys.stderr)
                return 1
            if args.set:
                from mission_io.params import VehicleParams

                params = VehicleParams(rec.link, sitl.sysid, timeout_s=0.5, retries=3)
                for item in args.set:
                    name, _, value = item.partition("=")
                    params.set(name, float(value))
            mark = rec.mark()
            speed = float((plan.get("vehicle") or {}).get("speed_m_s", 1.0))
            complete = rec.complete.wait(3.0 * length_m(planned) / speed / args.speedup + 60.0)
            time.sleep(0.5)
            drive = rec.result(since=mark)
        finally:
            rec.close()
    raw = mtusp.read_map(str(args.map))
    track = drive.track_xy
    off = distance_to_polyline(track, planned) if len(track) else np.zeros(0)
    figures = {"plan": str(args.plan), "model": args.model, "complete": bool(complete), "positions": int(len(track)),
               "in_obstacles": share_in_obstacles(raw, track),
               "in_obstacles_inflated": share_in_obstacles(mtusp.inflate(raw, robot_radius), track),
               "off_path_max_m": float(off.max()) if len(off) else None,
               "off_path_p95_m": float(np.percentile(off, 95)) if len(off) else None,
               "planned_m": length_m(planned), "driven_m": length_m(track), "set": args.set}
    print(json.dumps(figures))
    Path(args.out_prefix + ".json").write_text(json.dumps(figures, indent=1) + "\n")
    save_drive_png(Path(args.out_prefix + ".png"), raw, planned, track,
                   f"SITL {args.model}: {100 * figures['in_obstacles']:.1f} % of {figures['positions']} positions "
                   f"in obstacles, at most {figures['off_path_max_m'] or 0:.2f} m off the path")
    return 0 if complete else 1


if __name__ == "__main__":
    raise SystemExit(main())
