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
# (mission_io.autopilot.ardupilot.CAR_POS_P / CAR_VEL_P); at PSC_POS_P 0.5 alone the SITL car ran up to
# 2.7 m off some plans and into the boxes (docs/sitl.md).


@pytest.mark.parametrize("steering", ["car", "skid"])
def test_full_drive_on_a_ros_map(steering, tmp_path, capsys):
    model, instance, flags = CASES[steering]
    yaml, plan_path, plan = _plan(tmp_path, flags)
    assert plan["vehicle"]["steering"] == steering and plan["verification"]["ok"]
    figures = _drive(yaml, plan_path, plan, model=model, instance=instance, start=START, range_m=RANGE_M,
                     cell_m=CELL_M, name=steering, capsys=capsys, tmp_path=tmp_path)
    assert figures["in_obstacles_raw"] == 0.0, figures
    assert figures["seen_share"] == 1.0, figures
    assert 0.9 < figures["driven_over_planned"] < 1.5, figures
    assert any("WP_SPEED" in line for line in figures["upload"]), figures   # the settings were applied


def test_a_car_reverses_out_of_the_dead_ends_of_a_warehouse(tmp_path, capsys):
    """Issue 21: one car (turning radius 1 m) on the 3 cm warehouse map, whose northern aisles are dead
    ends 1.9 m wide for the robot's centre: its plan backs out of them (DO_SET_REVERSE in the mission),
    and ArduPilot's car drives it to the end with no reported position in a shelf."""
    from mtusp.app import main
    from tests.sitl.drive import write_warehouse

    yaml = write_warehouse(tmp_path / "map")
    plan_path = tmp_path / "plan.json"
    start, range_m, cell_m = (0.0, 0.0), 8.0, 0.24
    code = main(["plan", str(yaml), "--range", str(range_m), "--start", "0,0", "--cell", str(cell_m),
                 "--robot-radius", str(ROBOT_RADIUS_M), "--speed", str(SPEED_M_S), "--steering", "car",
                 "--turn-radius", "1.0", "--seconds", "15", "--seed", "1", "--out", str(plan_path), "--quiet"])
    assert code == 0, f"mtusp plan exit {code}"
    plan = json.loads(plan_path.read_text())
    reverse = plan["vehicles"][0].get("reverse", [])
    runs = sum(1 for k, i in enumerate(reverse) if k == 0 or reverse[k - 1] != i - 1)
    assert runs >= 1, "the plan never reverses"
    figures = _drive(yaml, plan_path, plan, model="rover", instance=32, start=start, range_m=range_m,
                     cell_m=cell_m, name="car-warehouse", capsys=capsys, tmp_path=tmp_path)
    figures["reversals"] = runs
    print(json.dumps(figures))
    assert figures["in_obstacles_raw"] == 0.0, figures
    assert figures["seen_share"] > 0.99, figures
    assert 0.9 < figures["driven_over_planned"] < 1.5, figures


def test_a_car_drives_clean_on_a_first_window_while_the_rest_goes_up(tmp_path, capsys):
    """Issue 21, fleet.window for cars: the SITL car starts on the first window of its mission (as
    the bridge computes it) and, once under way, the whole mission goes up again while it drives.
    Every item restarts the command it drives ("restarted command"), and under way the car keeps
    its curved track: no position in an obstacle, and no longer a path than a whole upload gives."""
    model, instance, flags = CASES["car"]
    yaml, plan_path, plan = _plan(tmp_path, flags)
    assert plan["verification"]["ok"]
    figures = _drive(yaml, plan_path, plan, model=model, instance=33, start=START, range_m=RANGE_M,
                     cell_m=CELL_M, name="car-window", capsys=capsys, tmp_path=tmp_path, window=True)
    assert figures["first_items"] < figures["items"]
    assert figures["restarts"] > 0, figures        # the rest did go up while it drove
    assert figures["in_obstacles_raw"] == 0.0, figures
    assert figures["seen_share"] == 1.0, figures
    assert 0.9 < figures["driven_over_planned"] < 1.12, figures     # whole uploads: 1.05-1.07 (docs/sitl.md)


def _start_on_a_window(url: str, sysid: int, plan_path: Path, frame, speedup: float, rec) -> tuple[int, int]:
    """What the bridge does with a long mission: its first window uploaded and started, then (a car once
    under way) the whole mission uploaded (verified) while the rover drives. SITL at SPEEDUP 5-10 takes about 55 ms of
    simulated time an item (fleet.window assumes 20, SPEEDUP 1): the window is computed for a rover
    three times as fast. Returns (first items, items)."""
    from fleet.bridge import waypoint_map
    from fleet.window import first_items, rest_after
    from mission_io import MavLink, plan_to_missions
    from mission_io.items import Mission
    from mission_io.protocol import start_mission, upload_mission
    from mtusp.document import Plan

    doc = Plan.from_json(json.loads(plan_path.read_text()))
    vp = doc.vehicles[0]
    mission = plan_to_missions(doc, frame, "ardupilot")[vp.id]
    wmap, _ = waypoint_map(mission, len(vp.waypoints))
    pace = 3.0 if speedup > 1 else 1.0
    k = first_items(len(mission.items), wmap, vp.waypoints, flavour="ardupilot", steering="car",
                    speed_m_s=pace * doc.vehicle.speed_m_s)
    head = Mission(mission.vehicle_id, mission.flavour, mission.items[:k], mission.home,
                   home_alt_m=mission.home_alt_m)
    with MavLink(url) as link:
        link.wait_heartbeat(sysid, 10.0)
        upload_mission(link, sysid, head, timeout_s=1.0, retries=3, verify=True)
        start_mission(link, sysid, timeout_s=1.0)
        # as the bridge: a car's rest goes up once it has reached its waypoint rest_after("car")
        seq = min(q for q, wp in wmap.items() if wp >= rest_after("car"))
        assert rec.wait_reached(seq, 60.0), f"item {seq} not reached"
        upload_mission(link, sysid, mission, timeout_s=1.0, retries=3, verify=True)
    return k, len(mission.items)


def _drive(yaml: Path, plan_path: Path, plan: dict, *, model: str, instance: int, start, range_m: float,
           cell_m: float, name: str, capsys, tmp_path: Path, window: bool = False) -> dict:
    """Upload the plan's first vehicle to a fresh SITL (``mtusp upload --start``; with ``window`` the
    upload sets its parameters and the mission goes up as the bridge sends it,
    :func:`_start_on_a_window`), record the drive to the end; the figures (also
    ``sitl-drive-<name>.json`` / ``.png`` in ``MTUSP_SITL_OUT``)."""
    import mtusp
    import mtusp.maps
    from mtusp.app import main
    from mtusp.grid import reachable_from_points

    planned = np.asarray(plan["vehicles"][0]["waypoints"], dtype=float)
    lat, lon, alt, _ = DEFAULT_HOME
    frame = origin_for(lat, lon, alt, start)
    # the rover stands at the start facing its first leg (a car's path begins with that heading)
    home = (lat, lon, alt, heading_deg(planned))
    with running_sitl(instance, model=model, speedup=SPEEDUP, home=home) as sitl:
        rec = TrackRecorder(sitl.urls[1], sitl.sysid, frame)
        try:
            capsys.readouterr()
            code = main(["upload", str(plan_path), "--origin", f"{frame.lat_deg!r},{frame.lon_deg!r},{alt}",
                         "--vehicle", f"ugv1={sitl.url}", "--timeout", "1", "--heartbeat-timeout", "10"]
                        + ([] if window else ["--start"]))
            upload_out = capsys.readouterr().out
            assert code == 0, upload_out
            mark = rec.mark()
            items = _start_on_a_window(sitl.url, sitl.sysid, plan_path, frame, SPEEDUP, rec) if window else None
            extra = os.environ.get("MTUSP_SITL_EXTRA_PARAMS")   # experiments only: NAME=VALUE,... after the upload's
            if extra:
                from mission_io.params import VehicleParams

                params = VehicleParams(rec.link, sitl.sysid, timeout_s=0.5, retries=3)
                for item in extra.split(","):
                    key, value = item.split("=")
                    params.set(key, float(value))
            budget_s = 3.0 * length_m(planned) / SPEED_M_S / SPEEDUP + 60.0
            assert rec.complete.wait(budget_s), f"mission not complete after {budget_s:.0f} s wall"
            time.sleep(0.5)
            drive = rec.result(since=mark)
        finally:
            rec.close()
    # judged on the map as drawn, on it inflated by the robot radius, and on the planning grid
    raw = mtusp.read_map(str(yaml))
    inflated = mtusp.inflate(raw, ROBOT_RADIUS_M)
    grid = mtusp.maps.load_map(str(yaml), robot_radius_m=ROBOT_RADIUS_M, cell_m=cell_m)
    target = reachable_from_points(grid, [start])
    seen = mtusp.seen_mask(grid, drive.track_xy, range_m)
    figures = {
        "case": name, "sitl_model": model, "speedup": SPEEDUP, "positions": int(len(drive.track_xy)),
        "in_obstacles_raw": share_in_obstacles(raw, drive.track_xy),
        "in_obstacles_inflated_by_robot_radius": share_in_obstacles(inflated, drive.track_xy),
        "in_blocked_planning_cells": share_in_obstacles(grid, drive.track_xy),
        "planned_m": length_m(planned), "driven_m": length_m(drive.track_xy),
        "seen_share": float((seen & target).sum() / target.sum()), "target_cells": int(target.sum()),
        "waypoints": int(len(planned)), "wall_s": round(drive.wall_s, 1),
        "upload": [line for line in upload_out.splitlines() if "set " in line or "steering" in line],
        "restarts": sum("restarted command" in t for t in drive.texts),
    }
    if items is not None:
        figures["first_items"], figures["items"] = items
    figures["driven_over_planned"] = figures["driven_m"] / figures["planned_m"]
    out = Path(os.environ.get("MTUSP_SITL_OUT", tmp_path))
    out.mkdir(parents=True, exist_ok=True)
    (out / f"sitl-drive-{name}.json").write_text(json.dumps(figures, indent=1) + "\n")
    save_drive_png(out / f"sitl-drive-{name}.png", raw, planned, drive.track_xy,
                   f"ArduPilot Rover SITL ({model}), {name} plan, {SPEED_M_S:g} m/s\n"
                   f"{100 * figures['in_obstacles_raw']:.1f} % of {figures['positions']} positions in obstacles, "
                   f"driven/planned {figures['driven_over_planned']:.2f}, seen {100 * figures['seen_share']:.1f} %")
    print(json.dumps(figures))
    assert drive.complete and len(drive.track_xy) > 50
    return figures
