"""The autopilot's fence on ArduPilot Rover SITL: `mtusp upload` with a keep-out plan puts the
fence and rally point up, reads them back, enables the fence, and a rover sent through an
exclusion zone is stopped by the autopilot: FENCE_MARGIN short of it by Rover's avoidance (AVOID_ENABLE's fence
bit, the default), and with avoidance off by the breach (FENCE_ACTION hold).

Skipped where the SITL is absent (see tests/sitl/harness.py). Instance 40 (rover-skid, SPEEDUP 5).
"""

from __future__ import annotations

import json
import os
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")

from tests.sitl.harness import DEFAULT_HOME, running_sitl, skip_reason  # noqa: E402

pytestmark = pytest.mark.skipif(skip_reason() is not None, reason=skip_reason() or "")

from mission_io.fence import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, download_items, fence_items  # noqa: E402
from mission_io.geodesy import GeoFrame  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.params import VehicleParams  # noqa: E402
from mtusp.zones import KeepOut, Zone, ZoneKind  # noqa: E402
from tests.mission_io.test_fence import Watch  # noqa: E402

LAT, LON, ALT = DEFAULT_HOME[:3]
FRAME = GeoFrame(LAT, LON, ALT)
BOX = Zone(ZoneKind.EXCLUSION, ((15.0, -10.0), (30.0, -10.0), (30.0, 10.0), (15.0, 10.0)))
KEEP_OUT = KeepOut((BOX, Zone(ZoneKind.INCLUSION, centre_m=(0.0, 0.0), radius_m=150.0)))
HOLD, AUTO = 4, 10


def test_upload_reads_back_and_a_rover_driven_at_the_fence_is_held(tmp_path, capsys):
    from mtusp.app import main

    plan = {"vehicles": [{"id": "ugv1", "waypoints": [[0.0, 0.0], [45.0, 0.0]], "surveillance": [1]}],
            "sensor_range": 20.0, "alpha": 1.0, "keep_out": KEEP_OUT.to_json(),
            "vehicle": {"steering": "skid", "speed_m_s": 2.0}}
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))
    with running_sitl(40, sysid=1, model="rover-skid") as sitl:
        with MavLink(sitl.url, source_system=246) as link:
            link.wait_heartbeat(1, timeout=20)
            watch = Watch(link, 1, FRAME)
            rc = main(["upload", str(path), "--origin", f"{LAT},{LON},{ALT}", "--vehicle", f"ugv1={sitl.urls[1]}",
                       "--start", "--fence", "hold", "--heartbeat-timeout", "20"])
            out, err = capsys.readouterr()
            assert rc == 0, err
            assert "ugv1: fence of 5 items and 1 rally point(s) uploaded and verified, FENCE_ENABLE 1" in out
            t_start = time.monotonic()
            got = download_items(link, 1, MISSION_TYPE_FENCE, vehicle="sitl", timeout_s=1.0, retries=5)
            assert [(i.command, i.param1, i.x, i.y) for i in got] == \
                   [(i.command, i.param1, i.x, i.y) for i in fence_items(KEEP_OUT, FRAME)]
            (rally,) = download_items(link, 1, MISSION_TYPE_RALLY, vehicle="sitl", timeout_s=1.0, retries=5)
            assert rally.command == 5100
            params = VehicleParams(link, 1, timeout_s=0.5, retries=3)
            assert params.get("FENCE_ENABLE") == 1 and params.get("FENCE_ACTION") == 2
            # AVOID_ENABLE's fence bit (Rover's default): it stops FENCE_MARGIN (2 m) short, still in AUTO
            stopped = watch.wait(lambda: watch.track and watch.track[-1][0] > 12.0, 60.0)
            assert stopped, (watch.modes[-3:], watch.track[-1:], watch.texts[-5:])
            t_stop = time.monotonic() - t_start
            time.sleep(2.0)                                   # 10 s of SITL time: it stays put
            xs = [x for x, _ in watch.track]
            assert 12.0 < max(xs) < 13.5 and watch.modes[-1] == AUTO, (max(xs), watch.modes[-1])
            # without avoidance it drives on into the box, breaches, and FENCE_ACTION holds it
            params.set("AVOID_ENABLE", 0)
            t_off = time.monotonic()
            held = watch.wait(lambda: watch.modes[-1] == HOLD, 30.0)
            assert held, (watch.modes[-3:], watch.track[-1:], watch.texts[-5:])
            t_held = time.monotonic() - t_off
            time.sleep(2.0)
            xs = [x for x, _ in watch.track]
            assert 15.0 < max(xs) < 17.5, max(xs)             # held just past the fence line (15 m)
            assert watch.modes[-1] == HOLD
            print(f"SITL fence: avoidance stop at {max(x for x, _ in watch.track if x < 14):.2f} m "
                  f"{t_stop:.1f} s after the start; AVOID_ENABLE 0 -> HOLD {t_held:.2f} s later at {max(xs):.2f} m; "
                  f"texts {[t for t in watch.texts if 'ence' in t]}")
