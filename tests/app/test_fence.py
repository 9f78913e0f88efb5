"""``mtusp upload --fence`` and ``mtusp download`` with a keep-out plan, against a mock rover over
loopback: the fence goes up (or not), a rover driven at it is stopped by the (mock) autopilot, and
the fence and rally points come back into the downloaded plan file. Encoding, upload and read-back
(mission_io.fence): tests/mission_io/test_fence.py, whose rover fixture these tests share."""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")

from mission_io.fence import MISSION_TYPE_FENCE, download_items  # noqa: E402
from mission_io.params import VehicleParams  # noqa: E402
from mtusp.app import main  # noqa: E402
from tests.mission_io.test_fence import FAST, FRAME, KEEP_OUT, Watch, rover  # noqa: E402, F401  (the fixture)


def _plan_through_the_box(tmp_path: Path) -> str:
    plan = {"vehicles": [{"id": "ugv1", "waypoints": [[0.0, 0.0], [100.0, 0.0]], "surveillance": [1]}],
            "sensor_range": 20.0, "alpha": 1.0, "keep_out": KEEP_OUT.to_json()}
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan))
    return str(path)


def test_a_rover_driven_at_the_fence_stops_at_its_margin_in_auto(rover, tmp_path, capsys):
    """AVOID_ENABLE's fence bit (Rover's default): it stops FENCE_MARGIN short and stays in AUTO, as SITL."""
    f, link = rover
    watch = Watch(link, 1)
    assert main(["upload", _plan_through_the_box(tmp_path), "--origin", "47,8,0", "--vehicle",
                 f"ugv1={f.rovers[0].url}", "--start", "--keep-params", "--timeout", "0.3"]) == 0
    assert "FENCE_ACTION hold" in capsys.readouterr().out          # hold: the default with keep-out zones
    assert watch.wait(lambda: watch.track and watch.track[-1][0] > 37.0, 20.0), watch.track[-1:]
    time.sleep(1.0)                                                 # 10 s of the rover's time
    xs = [x for x, _ in watch.track]
    assert 37.0 < max(xs) < 38.2 and watch.modes[-1] == 10, (max(xs), watch.modes[-1])


@pytest.mark.parametrize("action, mode", [("hold", 4), ("rtl", 11)])
def test_mtusp_upload_puts_the_fence_up_and_a_rover_driven_at_it_is_stopped(rover, tmp_path, capsys, action, mode):
    """Without avoidance (AVOID_ENABLE 0) the rover breaches the fence and FENCE_ACTION acts."""
    f, link = rover
    VehicleParams(link, 1, **FAST).set("AVOID_ENABLE", 0)
    watch = Watch(link, 1)
    rc = main(["upload", _plan_through_the_box(tmp_path), "--origin", "47,8,0", "--vehicle",
               f"ugv1={f.rovers[0].url}", "--start", "--fence", action, "--keep-params", "--timeout", "0.3"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "ugv1: fence of 5 items and 1 rally point(s) uploaded and verified, FENCE_ENABLE 1" in out
    t0 = time.monotonic()
    # (the start passes through HOLD before AUTO: the breach's mode is the one after AUTO)
    assert watch.wait(lambda: 10 in watch.modes and mode in watch.modes[watch.modes.index(10):], 20.0), \
        (watch.modes[-3:], watch.track[-1:])
    if action == "hold":  # the mode's heartbeat can come before the reports of the last metre: wait until stopped
        seen = len(watch.track)
        assert watch.wait(lambda: len(watch.track) >= seen + 2 and math.dist(*watch.track[-2:]) < 0.05, 10.0), \
            watch.track[-3:]
    reached_x = max(x for x, _ in watch.track)
    # HOLD stops it where it breached (checked at 10 Hz, 0.2 m at 2 m/s); RTL first brakes from 2 m/s at
    # 1 m/s/s (2 m) before it turns back, its peak seen between two position reports
    assert (39.5 if action == "hold" else 37.0) < reached_x < (40.5 if action == "hold" else 43.0), reached_x
    if action == "rtl":                               # back to its rally point, its start
        assert watch.wait(lambda: abs(watch.track[-1][0]) < 2.0, 30.0), watch.track[-1]
    else:
        time.sleep(0.5)
        assert max(x for x, _ in watch.track) == reached_x
    print(f"fence {action}: breach to mode {mode} seen {time.monotonic() - t0:.2f} s after the first report")


def test_mtusp_upload_fence_off_and_a_plan_without_zones(rover, tmp_path, capsys):
    f, link = rover
    args = ["--origin", "47,8,0", "--vehicle", f"ugv1={f.rovers[0].url}", "--keep-params", "--timeout", "0.3"]
    assert main(["upload", _plan_through_the_box(tmp_path), "--fence", "off", *args]) == 0
    assert "fence of" not in capsys.readouterr().out
    assert download_items(link, 1, MISSION_TYPE_FENCE, vehicle="ugv1", **FAST) == []
    plain = json.loads(Path(_plan_through_the_box(tmp_path)).read_text())
    del plain["keep_out"]
    (tmp_path / "plain.json").write_text(json.dumps(plain))
    assert main(["upload", str(tmp_path / "plain.json"), "--fence", "hold", *args]) == 2
    assert "the plan has no keep-out zones" in capsys.readouterr().err


def test_mtusp_download_reads_the_fence_and_rally_points_into_the_plan_file(rover, tmp_path, capsys):
    f, link = rover
    assert main(["upload", _plan_through_the_box(tmp_path), "--origin", "47,8,0", "--vehicle",
                 f"ugv1={f.rovers[0].url}", "--keep-params", "--timeout", "0.3"]) == 0
    out_file = tmp_path / "got.plan"
    assert main(["download", "--vehicle", f"ugv1={f.rovers[0].url}", "--out", str(out_file), "--timeout", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "ugv1: fence of 5 items and 1 rally point(s) in its geoFence and rallyPoints" in out
    doc = json.loads(out_file.read_text())
    (poly,) = doc["geoFence"]["polygons"]
    assert poly["inclusion"] is False and len(poly["polygon"]) == 4
    lat, lon, _ = FRAME.to_wgs84(60.0, 10.0)
    assert poly["polygon"][2] == pytest.approx([lat, lon], abs=1e-7)
    (circle,) = doc["geoFence"]["circles"]
    assert circle["inclusion"] is True and circle["circle"]["radius"] == 200.0
    (point,) = doc["rallyPoints"]["points"]
    assert point == pytest.approx([47.0, 8.0, 0.0], abs=1e-7)


@pytest.fixture
def px4_rover():
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.link import MavLink

    with MockFleet.spawn([RoverSpec(sysid=1, time_scale=5.0, speed_m_s=2.0, flavour="px4", home_lat_deg=47.0,
                                    home_lon_deg=8.0)]) as f:
        with MavLink(f.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            yield f, link


def test_a_px4_rover_gets_px4s_fence_parameters_and_its_breach_holds_it(px4_rover, tmp_path, capsys):
    """PX4 keeps the same fence and rally items, armed by GF_ACTION (no FENCE_* of ArduPilot's): the mock's
    PX4 refuses FENCE_ENABLE as PX4 does (no such parameter), so ArduPilot's settings would fail here."""
    f, link = px4_rover
    watch = Watch(link, 1)
    rc = main(["upload", _plan_through_the_box(tmp_path), "--origin", "47,8,0", "--vehicle", f"ugv1={f.rovers[0].url}",
               "--flavour", "px4", "--start", "--fence", "hold", "--keep-params", "--timeout", "0.3"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "ugv1: fence of 5 items and 1 rally point(s) uploaded and verified, GF_ACTION hold (" in out, out
    assert VehicleParams(link, 1, **FAST).get("GF_ACTION") == 2                       # hold mode
    got = download_items(link, 1, MISSION_TYPE_FENCE, vehicle="ugv1", **FAST)
    assert [i.command for i in got] == [5002] * 4 + [5003]
    mission, loiter = (4 << 16) | (4 << 24), (4 << 16) | (3 << 24)                     # AUTO.MISSION, AUTO.LOITER
    assert watch.wait(lambda: mission in watch.modes and loiter in watch.modes[watch.modes.index(mission):], 20.0), \
        (watch.modes[-3:], watch.track[-1:])
    seen = len(watch.track)
    assert watch.wait(lambda: len(watch.track) >= seen + 2 and math.dist(*watch.track[-2:]) < 0.05, 10.0)
    assert 39.5 < max(x for x, _ in watch.track) < 40.5                # held where it breached (no avoidance)


@pytest.mark.parametrize("flavour, before", [("ardupilot", {"FENCE_ENABLE": 0.0, "FENCE_TYPE": 6.0, "FENCE_ACTION": 1.0}),
                                             ("px4", {"GF_ACTION": 2.0})])
def test_the_fences_parameters_are_recorded_and_params_restore_puts_them_back(tmp_path, capsys, flavour, before):
    """`mtusp upload --fence` records the fence parameters it changed beside the plan as the navigation
    settings are; `mtusp params restore` gives the old values back."""
    from fleet.mock import MockFleet, RoverSpec
    from mission_io.link import MavLink
    from mission_io.paramrecord import ParamRecord

    with MockFleet.spawn([RoverSpec(sysid=1, speed_m_s=2.0, flavour=flavour, home_lat_deg=47.0, home_lon_deg=8.0)]) as f:
        url = f.rovers[0].url
        action = "hold" if flavour == "ardupilot" else "report"   # each other than the mock's default
        assert main(["upload", _plan_through_the_box(tmp_path), "--origin", "47,8,0", "--vehicle", f"ugv1={url}",
                     "--flavour", flavour, "--fence", action, "--keep-params", "--timeout", "0.3"]) == 0, \
            capsys.readouterr().err
        record = ParamRecord.read(tmp_path / "params-ugv1.json")
        assert {c.name: c.old for c in record.changes} == before, record.changes
        capsys.readouterr()
        assert main(["params", "restore", str(tmp_path / "params-ugv1.json")]) == 0, capsys.readouterr().err
        with MavLink(url) as link:
            link.wait_heartbeat(1, 5.0)
            got = {n: v.value for n, v in VehicleParams(link, 1, **FAST).read_many(list(before)).items()}
    assert got == before
