"""``mtusp run`` with three ArduPilot Rover 4.7 SITL skid rovers, as a user runs it (the CLI, a
scenario TOML with a ROS map, ``[planner] cell_m`` and a ``[vehicle]`` table): one rover's
autopilot is SIGKILLed mid-run, another is made stuck mid-run (alive, armed, heartbeating, but
switched to HOLD behind the coordinator's back); the coordinator replans the first at once,
notices the second stall, tries its recovery (skip to the next waypoint), gives it up, replans,
and the survivor finishes: every reachable cell seen.

SITL instances 33, 34, 35 (SPEEDUP 5), stopped by PID whatever happens; ``mtusp run`` is a child
process ended by PID too.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from contextlib import ExitStack
from pathlib import Path

import numpy as np
import pytest

from tests.sitl.drive import (TrackRecorder, boot_skid_fleet, fleet_scenario, origin_for, save_drive_png, start_run,
                              wait_for, write_hall)
from tests.sitl.harness import DEFAULT_HOME, skip_reason

pytestmark = pytest.mark.skipif(skip_reason() is not None, reason=skip_reason() or "")

SPEEDUP = float(os.environ.get("MTUSP_SITL_SPEEDUP", "5"))
INSTANCES = (33, 34, 35)
IDS = ("ugv1", "ugv2", "ugv3")
STARTS = ((2.0, 2.0), (4.0, 2.0), (2.0, 4.5))
RANGE_M = 3.0
KILLED, STUCK = "ugv2", "ugv3"


def test_mtusp_run_three_sitl_rovers_one_killed_one_stuck(tmp_path):
    import mtusp
    import mtusp.maps
    from fleet.zconfig import loopback_endpoint
    from mission_io.protocol import hold_if_driving
    from mtusp.grid import reachable_from_points

    lat, lon, alt, _ = DEFAULT_HOME
    frame = origin_for(lat, lon, alt, STARTS[0])
    yaml = write_hall(tmp_path / "map")
    out_dir = tmp_path / "run-out"
    stdout_path = tmp_path / "run.stdout"
    with ExitStack() as stack:
        sitls = boot_skid_fleet(stack, INSTANCES, STARTS, frame, alt, SPEEDUP)   # all ready, or none left
        recorders = {}
        for v, s in zip(IDS, sitls):
            recorders[v] = TrackRecorder(s.urls[1], s.sysid, frame)
            stack.callback(recorders[v].close)
        scenario = fleet_scenario(tmp_path / "scenario.toml", yaml, frame, list(zip(IDS, sitls)), loopback_endpoint(),
                                  sensor_range_m=RANGE_M, time_scale=SPEEDUP)
        proc = start_run(stack, scenario, out_dir, stdout_path)
        text = lambda: stdout_path.read_text()
        # mid-run: the killed rover has reached three items of plan v1
        wait_for(lambda: len(recorders[KILLED].reached) >= 3 or proc.poll() is not None, 180, f"{KILLED} driving")
        os.kill(sitls[1].pid, signal.SIGKILL)
        killed_at = time.monotonic()
        wait_for(lambda: "replanned v2" in text() or proc.poll() is not None, 60, "the replan after the kill")
        # then the stuck one, once it drives plan v2: alive, armed, heartbeating, but held (mode HOLD, set
        # behind the coordinator's back, as a failsafe or a person at the rover would)
        n = len(recorders[STUCK].reached)
        wait_for(lambda: len(recorders[STUCK].reached) >= n + 1 or proc.poll() is not None, 60, f"{STUCK} driving v2")
        assert hold_if_driving(recorders[STUCK].link, sitls[2].sysid, timeout_s=0.5, retries=3), f"{STUCK} not driving"
        stuck_at = time.monotonic()
        stuck_pos = recorders[STUCK].position_xy()
        try:
            code = proc.wait(300)
        except subprocess.TimeoutExpired:
            code = None
        drives = {v: r.result() for v, r in recorders.items()}
        stuck_end = recorders[STUCK].position_xy()
    log = stdout_path.read_text()
    print(log)
    assert code == 0, log
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["outcome"] == "complete" and summary["coverage"] == 1.0, summary["message"]
    causes = {l["vehicle"]: l["cause"] for l in summary["losses"]}
    assert causes[KILLED] in ("heartbeat", "liveliness", "silence") and causes[STUCK] == "stalled", causes
    assert set(causes) == {KILLED, STUCK}
    stall = next(s for s in summary["stalls"] if s["vehicle"] == STUCK)
    assert stall["recovery"].startswith("skip") and stall["recovery_ok"] and stall["outcome"] == "lost", stall
    assert f"{STUCK} STALLED" in log and f"{STUCK}: recovery: skip" in log and f"{STUCK} LOST: stalled" in log
    # a survivor that waits behind the stuck rover may be replanned around it first (reason "deadlock")
    replans = [r for r in summary["replans"] if r["reason"] != "deadlock"]
    assert [r["reason"] for r in replans[:2]] == ["dropout", "dropout"], summary["replans"]
    assert [r["lost"] for r in replans[:2]] == [[KILLED], [STUCK]]
    # the stuck rover did stay put (the fault held), and the survivor drove on to the end
    assert np.hypot(stuck_end[0] - stuck_pos[0], stuck_end[1] - stuck_pos[1]) < 1.5
    # independent coverage: what the autopilots themselves reported, through mtusp.seen_mask
    grid = mtusp.maps.load_map(str(yaml), robot_radius_m=0.3, cell_m=0.5)
    target = reachable_from_points(grid, list(STARTS))
    pts = np.vstack([d.track_xy for d in drives.values() if len(d.track_xy)])
    seen = mtusp.seen_mask(grid, pts, RANGE_M)
    seen_share = float((seen & target).sum() / target.sum())
    raw = mtusp.read_map(str(yaml))
    from tests.sitl.drive import share_in_obstacles

    figures = {"seen_share_reported": seen_share, "summary_coverage": summary["coverage"],
               "in_obstacles_raw": share_in_obstacles(raw, pts), "positions": int(len(pts)),
               "losses": summary["losses"], "stalls": summary["stalls"],
               "replans": [{k: r[k] for k in ("version", "reason", "lost", "latency_s")} for r in summary["replans"]],
               "killed_to_replanned_s": next((r["latency_s"] for r in summary["replans"] if r["lost"] == [KILLED]), None),
               "stuck_to_lost_s": None, "duration_s": summary["duration_s"]}
    lost_line = next(line for line in log.splitlines() if f"{STUCK} LOST: stalled" in line)
    stall_line = next(line for line in log.splitlines() if f"{STUCK} STALLED" in line)
    figures["stall_line"], figures["lost_line"] = stall_line.strip(), lost_line.strip()
    dest = Path(os.environ.get("MTUSP_SITL_OUT", tmp_path))
    dest.mkdir(parents=True, exist_ok=True)
    (dest / "sitl-fleet.json").write_text(json.dumps(figures, indent=1) + "\n")
    (dest / "sitl-fleet.stdout").write_text(log)
    if (out_dir / "paths.png").exists():
        (dest / "sitl-fleet.png").write_bytes((out_dir / "paths.png").read_bytes())
    print(json.dumps(figures))
    assert seen_share >= 0.99, figures
    assert figures["in_obstacles_raw"] == 0.0, figures
