"""A whole plan driven by ArduPilot Rover 4.7 SITL, as a user runs it: ``mtusp plan`` on a ROS map for
the rover's steering, ``mtusp upload --start`` (which sets the navigation parameters), then the
rover drives to the end while its reported positions are recorded.

Checked from the reported positions alone: none inside an obstacle of the map as drawn (not
inflated; the share inside the map inflated by the robot radius is reported too), every
reachable cell of the planning grid seen (``mtusp.seen_mask`` on the reported track), and the
driven length against the planned one. One SITL instance per test (30: skid, 31: car), stopped
by its process group. With ``MTUSP_SITL_OUT=DIR`` each test also writes its figure and figures
(``sitl-drive-<steering>.png`` / ``.json``) there.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

from tests.sitl.drive import (HALL_M, TrackRecorder, heading_deg, length_m, origin_for, save_drive_png,
                              share_in_obstacles, write_hall)
from tests.sitl.harness import DEFAULT_HOME, running_sitl, skip_reason

pytestmark = pytest.mark.skipif(skip_reason() is not None, reason=skip_reason() or "")

SPEEDUP = float(os.environ.get("MTUSP_SITL_SPEEDUP", "10"))  # one SITL at a time: 10x keeps up
RANGE_M = 6.0
START = (2.0, 2.0)
ROBOT_RADIUS_M = 0.3
CELL_M = 0.5
SPEED_M_S = float(os.environ.get("MTUSP_SITL_DRIVE_SPEED", "1.0"))

CASES = {
    # steering: (SITL model, instance, mtusp plan flags)
    "skid": ("rover-skid", 30, ["--steering", "skid"]),
    "car": ("rover", 31, ["--steering", "car", "--turn-radius", os.environ.get("MTUSP_SITL_CAR_RADIUS", "1.2")]),
}


def _plan(tmp_path: Path, flags: list[str]) -> tuple[Path, Path, dict]:
    from mtusp.app import main

    yaml = write_hall(tmp_path / "map")
    plan = tmp_path / "plan.json"
    code = main(["plan", str(yaml), "--range", str(RANGE_M), "--start", f"{START[0]},{START[1]}",
                 "--cell", str(CELL_M), "--robot-radius", str(ROBOT_RADIUS_M), "--speed", str(SPEED_M_S),
                 *flags, "--seconds", "6", "--seed", "1", "--out", str(plan), "--quiet"])
    assert code == 0, f"mtusp plan exit {code}"
    return yaml, plan, json.loads(plan.read_text())


# The car tracks its dense curved path only with a firmer position controller than Rover's
# defaults: the upload raises PSC_POS_P to 1.0 and PSC_VEL_P to 4.0 for car plans
# (mission_io.navsettings.CAR_POS_P / CAR_VEL_P); at PSC_POS_P 0.5 alone the SITL car ran up to
# 2.7 m off some plans and into the boxes (docs/sitl.md).


@pytest.mark.parametrize("steering", ["car", "skid"])
def test_full_drive_on_a_ros_map(steering, tmp_path, capsys):
    import mtusp
    import mtusp.maps
    from mtusp.app import main
    from mtusp.grid import reachable_from_points

    model, instance, flags = CASES[steering]
    yaml, plan_path, plan = _plan(tmp_path, flags)
    assert plan["vehicle"]["steering"] == steering and plan["verification"]["ok"]
    planned = np.asarray(plan["vehicles"][0]["waypoints"], dtype=float)
    lat, lon, alt, _ = DEFAULT_HOME
    frame = origin_for(lat, lon, alt, START)
    # the rover stands at the start facing its first leg (a car's path begins with that heading)
    home = (lat, lon, alt, heading_deg(planned))
    with running_sitl(instance, model=model, speedup=SPEEDUP, home=home) as sitl:
        rec = TrackRecorder(sitl.urls[1], sitl.sysid, frame)
        try:
            capsys.readouterr()
            code = main(["upload", str(plan_path), "--origin", f"{frame.lat_deg!r},{frame.lon_deg!r},{alt}",
                         "--vehicle", f"ugv1={sitl.url}", "--start", "--timeout", "1", "--heartbeat-timeout", "10"])
            upload_out = capsys.readouterr().out
            assert code == 0, upload_out
            extra = os.environ.get("MTUSP_SITL_EXTRA_PARAMS")   # experiments only: NAME=VALUE,... after the upload's
            if extra:
                from mission_io.params import VehicleParams

                params = VehicleParams(rec.link, sitl.sysid, timeout_s=0.5, retries=3)
                for item in extra.split(","):
                    name, value = item.split("=")
                    params.set(name, float(value))
            mark = rec.mark()
            budget_s = 3.0 * length_m(planned) / SPEED_M_S / SPEEDUP + 60.0
            assert rec.complete.wait(budget_s), f"mission not complete after {budget_s:.0f} s wall"
            time.sleep(0.5)
            drive = rec.result(since=mark)
        finally:
            rec.close()
    # judged on the map as drawn (0.1 m cells), on it inflated by the robot radius, and on the planning grid
    raw = mtusp.read_map(str(yaml))
    inflated = mtusp.inflate(raw, ROBOT_RADIUS_M)
    grid = mtusp.maps.load_map(str(yaml), robot_radius_m=ROBOT_RADIUS_M, cell_m=CELL_M)
    target = reachable_from_points(grid, [START])
    seen = mtusp.seen_mask(grid, drive.track_xy, RANGE_M)
    figures = {
        "steering": steering, "sitl_model": model, "speedup": SPEEDUP, "positions": int(len(drive.track_xy)),
        "in_obstacles_raw": share_in_obstacles(raw, drive.track_xy),
        "in_obstacles_inflated_by_robot_radius": share_in_obstacles(inflated, drive.track_xy),
        "in_blocked_planning_cells": share_in_obstacles(grid, drive.track_xy),
        "planned_m": length_m(planned), "driven_m": length_m(drive.track_xy),
        "seen_share": float((seen & target).sum() / target.sum()), "target_cells": int(target.sum()),
        "waypoints": int(len(planned)), "wall_s": round(drive.wall_s, 1),
        "upload": [line for line in upload_out.splitlines() if "set " in line or "steering" in line],
    }
    figures["driven_over_planned"] = figures["driven_m"] / figures["planned_m"]
    out = Path(os.environ.get("MTUSP_SITL_OUT", tmp_path))
    out.mkdir(parents=True, exist_ok=True)
    (out / f"sitl-drive-{steering}.json").write_text(json.dumps(figures, indent=1) + "\n")
    save_drive_png(out / f"sitl-drive-{steering}.png", raw, planned, drive.track_xy,
                   f"ArduPilot Rover SITL ({model}), {steering} plan, {SPEED_M_S:g} m/s\n"
                   f"{100 * figures['in_obstacles_raw']:.1f} % of {figures['positions']} positions in obstacles, "
                   f"driven/planned {figures['driven_over_planned']:.2f}, seen {100 * figures['seen_share']:.1f} %")
    print(json.dumps(figures))
    assert drive.complete and len(drive.track_xy) > 50
    assert figures["in_obstacles_raw"] == 0.0, figures
    assert figures["seen_share"] == 1.0, figures
    assert 0.9 < figures["driven_over_planned"] < 1.5, figures
    assert any("WP_SPEED" in line for line in figures["upload"]), upload_out   # the settings were applied
