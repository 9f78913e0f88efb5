"""``mtusp run`` with three ArduPilot Rover 4.7 SITL skid rovers parked 1 m apart in a small
warehouse (a ROS map: three shelf rows, aisles 2 m wide), one SIGKILLed mid-run: the run ends
complete, and its own MCAP log shows no two rover bodies closer than the separation (every
``/fleet/<v>/fix`` at 10 Hz, ``mission_io.mcaplog.measure_separation``; the killed rover stays
where it stopped).

SITL instances 41, 42, 43 (SPEEDUP 5), stopped by PID whatever happens; ``mtusp run`` is a child
process ended by PID too. The figures go to ``$MTUSP_SITL_OUT/sitl-separation.json``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
from contextlib import ExitStack
from pathlib import Path

import numpy as np
import pytest

from tests.sitl.drive import (TrackRecorder, boot_skid_fleet, boxes_blocked, fleet_scenario, origin_for, start_run,
                              wait_for, write_ros_map)
from tests.sitl.harness import DEFAULT_HOME, skip_reason

pytestmark = pytest.mark.skipif(skip_reason() is not None, reason=skip_reason() or "")

SPEEDUP = float(os.environ.get("MTUSP_SITL_SPEEDUP", "5"))
INSTANCES = (41, 42, 43)
IDS = ("ugv1", "ugv2", "ugv3")
STARTS = ((1.5, 1.5), (2.5, 1.5), (3.5, 1.5))       # parked side by side, centres 1 m apart
KILLED = "ugv2"
RANGE_M = 3.0
ROBOT_RADIUS_M = 0.3

# 20 x 14 m on 0.1 m cells: walls, three shelf rows 12 m long with 2 m aisles between them and
# 3.5 m cross aisles at both ends.
WAREHOUSE_M = (20.0, 14.0)
RES_M = 0.1
SHELVES_M = ((4.0, 3.5, 16.0, 4.5), (4.0, 6.5, 16.0, 7.5), (4.0, 9.5, 16.0, 10.5))   # x0, y0, x1, y1
WALL_M = 0.3


def test_three_sitl_rovers_parked_1_m_apart_keep_their_separation_by_the_log(tmp_path):
    from fleet.zconfig import loopback_endpoint
    from mission_io.mcaplog import measure_separation
    lat, lon, alt, _ = DEFAULT_HOME
    frame = origin_for(lat, lon, alt, STARTS[0])
    yaml = write_ros_map(tmp_path / "map", "warehouse", boxes_blocked(WAREHOUSE_M, RES_M, SHELVES_M, WALL_M), RES_M)
    out_dir = tmp_path / "run-out"
    stdout_path = tmp_path / "run.stdout"
    with ExitStack() as stack:
        sitls = boot_skid_fleet(stack, INSTANCES, STARTS, frame, alt, SPEEDUP)   # all ready, or none left
        killed = IDS.index(KILLED)
        recorder = TrackRecorder(sitls[killed].urls[1], sitls[killed].sysid, frame)
        stack.callback(recorder.close)
        scenario = fleet_scenario(tmp_path / "scenario.toml", yaml, frame, list(zip(IDS, sitls)), loopback_endpoint(),
                                  sensor_range_m=RANGE_M, time_scale=SPEEDUP, robot_radius_m=ROBOT_RADIUS_M,
                                  run_timeout_s=400.0)
        proc = start_run(stack, scenario, out_dir, stdout_path)
        # mid-run: the killed rover has driven 3 m from where it was parked, among the others
        start = STARTS[killed]

        def away() -> bool:
            p = recorder.position_xy()
            return p is not None and np.hypot(p[0] - start[0], p[1] - start[1]) >= 3.0
        wait_for(lambda: away() or proc.poll() is not None, 240, f"{KILLED} driving")
        os.kill(sitls[killed].pid, signal.SIGKILL)
        try:
            code = proc.wait(420)
        except subprocess.TimeoutExpired:
            code = None
    log = stdout_path.read_text()
    print(log)
    assert code == 0, log
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["outcome"] == "complete" and summary["coverage"] == 1.0, summary["message"]
    # the killed rover is lost (on a loaded machine another may be lost and re-admitted too)
    assert KILLED in {l["vehicle"] for l in summary["losses"]}, summary["losses"]
    report = measure_separation(out_dir / "run.mcap")           # from the log alone
    least = report.least
    figures = {"least_body_gap_m": least.least_gap_m, "least_pair": [least.a, least.b],
               "least_centre_distance_m": least.least_distance_m, "least_at_s": least.least_at_s,
               "separation_m": report.separation_m, "separation_source": report.separation_source,
               "robot_radius_m": report.robot_radius_m, "kept": report.kept,
               "pairs": [p.to_json() for p in report.pairs], "duration_s": summary["duration_s"],
               "summary_least_body_gap_m": summary.get("least_body_gap_m")}
    dest = Path(os.environ.get("MTUSP_SITL_OUT", tmp_path))
    dest.mkdir(parents=True, exist_ok=True)
    (dest / "sitl-separation.json").write_text(json.dumps(figures, indent=1) + "\n")
    (dest / "sitl-separation.stdout").write_text(log)
    for name in ("run.mcap", "summary.json", "paths.png"):
        if (out_dir / name).exists():
            (dest / f"sitl-separation-{name}").write_bytes((out_dir / name).read_bytes())
    print(json.dumps(figures))
    assert report.vehicles == IDS and report.robot_radius_m == ROBOT_RADIUS_M
    assert summary["least_body_gap_m"] == pytest.approx(least.least_gap_m, abs=1e-3)
    assert "least body gap:" in log
    assert least.least_gap_m >= report.separation_m and report.kept, figures
