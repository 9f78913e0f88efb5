"""``--fence`` of ``mtusp upload`` (mtusp.app.fencing): the option and its default, the one-line
refusal of a fence for a plan without keep-out zones, and the upload step run against a mock
rover (MAVLink over UDP), whose fence, rally point and FENCE_ACTION are read back. And the run's
fence in a whole run (``fleet_run``): every bridge puts it up before the start (fleet.fencing's
keeper alone: tests/fleet/test_fencing.py)."""

from __future__ import annotations

import argparse
import os
import threading

import pytest

os.environ.setdefault("MAVLINK20", "1")

from fleet.events import AssignmentHeld  # noqa: E402
from fleet.mock import MockFleet, RoverSpec  # noqa: E402
from mission_io.fence import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, download_items, fence_items  # noqa: E402
from mission_io.geodesy import GeoFrame  # noqa: E402
from mission_io.link import MavLink  # noqa: E402
from mission_io.paramrecord import ParamRecord
from mission_io.params import VehicleParams  # noqa: E402
from mtusp.app.errors import CliError  # noqa: E402
from mtusp.app.fencing import FENCE_CHOICES, add_fence_option, fence_step  # noqa: E402
from mtusp.document import Plan  # noqa: E402
from mtusp.zones import KeepOut, Zone, ZoneKind  # noqa: E402
from tests.app.test_fleet_loop import FRAME as RUN_FRAME, area, fleet_run  # noqa: E402, F401  (the fixture)
from tests.fleet.test_fencing import FAR_BOX  # noqa: E402

FRAME = GeoFrame(47.0, 8.0, 0.0)
BOX = Zone(ZoneKind.EXCLUSION, ((40.0, -10.0), (60.0, -10.0), (60.0, 10.0), (40.0, 10.0)))
FAST = dict(timeout_s=0.3, retries=3, heartbeat_timeout_s=5.0)


def _plan(keep_out: KeepOut | None) -> Plan:
    data = {"vehicles": [{"id": "ugv1", "waypoints": [[1.0, 2.0], [100.0, 0.0]], "surveillance": [1]}],
            "sensor_range": 20.0, "alpha": 1.0}
    if keep_out is not None:
        data["keep_out"] = keep_out.to_json()
    return Plan.from_json(data)


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="t")
    add_fence_option(p)
    return p.parse_args(list(argv))


def test_the_option_takes_its_four_choices_and_defaults_to_none(capsys):
    assert FENCE_CHOICES == ("hold", "rtl", "report", "off")
    assert _args().fence is None and _args("--fence", "rtl").fence == "rtl"
    with pytest.raises(SystemExit):
        _args("--fence", "stop")
    assert "argument --fence: invalid choice: 'stop'" in capsys.readouterr().err


@pytest.mark.parametrize("argv, keep_out", [((), None), (("--fence", "off"), None), (("--fence", "off"), BOX)])
def test_no_keep_out_by_default_or_off_means_no_fence_step(argv, keep_out):
    plan = _plan(KeepOut((keep_out,)) if keep_out else None)
    assert fence_step(_args(*argv), plan, FRAME, **FAST) is None


@pytest.mark.parametrize("choice", ["hold", "rtl", "report"])
def test_a_fence_asked_for_a_plan_without_keep_out_zones_is_one_line(choice):
    with pytest.raises(CliError) as err:
        fence_step(_args("--fence", choice), _plan(None), FRAME, **FAST)
    assert str(err.value) == f"--fence {choice}: the plan has no keep-out zones (plan it with --keep-out FILE)"


@pytest.mark.parametrize("argv, action", [((), 2), (("--fence", "rtl"), 1)], ids=["default-hold", "rtl"])
def test_the_step_puts_the_plans_zones_and_start_on_the_rover_with_the_action_asked(argv, action):
    keep_out = KeepOut((BOX,))
    step = fence_step(_args(*argv), _plan(keep_out), FRAME, **FAST)
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=47.0, home_lon_deg=8.0)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)
            line = step("ugv1", link, 1)
            fence = download_items(link, 1, MISSION_TYPE_FENCE, vehicle="ugv1", timeout_s=0.3, retries=3)
            (rally,) = download_items(link, 1, MISSION_TYPE_RALLY, vehicle="ugv1", timeout_s=0.3, retries=3)
            params = VehicleParams(link, 1, timeout_s=0.3, retries=3)
            assert params.get("FENCE_ENABLE") == 1 and params.get("FENCE_ACTION") == action
    assert line.startswith("ugv1: fence of 4 items and 1 rally point(s) uploaded and verified"), line
    assert len(fence) == 4 and all(i.command == 5002 for i in fence)       # the box's four vertices
    lat, lon, _ = FRAME.to_wgs84(1.0, 2.0)                                 # the rally point: the plan's start
    assert (rally.x, rally.y) == (round(lat * 1e7), round(lon * 1e7))


def test_every_bridge_puts_the_fence_and_its_rally_point_up_before_the_start(area, tmp_path):  # noqa: F811
    keep_out = KeepOut((FAR_BOX,))
    with fleet_run(area, tmp_path, count=2, keep_out=keep_out, fence="hold") as run:
        held = threading.Event()
        run.hooks.append(lambda ev: held.set() if isinstance(ev, AssignmentHeld) else None)
        got: dict = {}

        def check():
            for v, rover in run.mocks.items():
                with MavLink(rover.url, source_system=246) as link:
                    link.wait_heartbeat(rover.sysid, timeout=5.0)
                    kw = dict(vehicle=v, timeout_s=0.5, retries=4)
                    got[v] = (download_items(link, rover.sysid, MISSION_TYPE_FENCE, **kw),
                              download_items(link, rover.sysid, MISSION_TYPE_RALLY, **kw),
                              VehicleParams(link, rover.sysid, timeout_s=0.5).get("FENCE_ENABLE"))

        run.when_reached("ugv1", 0.2, check)
        result = run.survey.run()
    assert result.outcome == "complete", result.message
    want = [(i.command, i.param1, i.x, i.y) for i in fence_items(keep_out, RUN_FRAME)]
    for v, (fence, rally, enabled) in got.items():
        assert [(i.command, i.param1, i.x, i.y) for i in fence] == want, v
        assert len(rally) == 1 and rally[0].command == 5100 and enabled == 1.0, v
        # the fence's parameters are in the run's record beside the navigation settings: restorable
        changes = {c.name: (c.old, c.new) for c in ParamRecord.read(tmp_path / f"params-{v}.json").changes}
        assert changes["FENCE_ENABLE"] == (0.0, 1.0) and changes["FENCE_ACTION"] == (1.0, 2.0), changes
    assert set(got) == {"ugv1", "ugv2"}
