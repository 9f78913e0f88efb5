"""The run's fence: a scenario's keep-out zones burnt into the area and carried by every assignment;
each bridge puts them on its mock rover as the fence, its start as the rally point, before the start
(read back here by a second MAVLink client on the rover)."""

from __future__ import annotations

import json
import threading

import pytest

from fleet.events import AssignmentHeld
from fleet.errors import ScenarioError
from fleet.records import Assignment
from fleet.scenario import scenario_from_dict
from mission_io.fence import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, download_items, fence_items
from mission_io.link import MavLink
from mission_io.params import VehicleParams
from mtusp.zones import KeepOut, Zone, ZoneKind
from tests.app.test_fleet_loop import FRAME, area, fleet_run  # noqa: F401  (the fixture)

FAR_BOX = Zone(ZoneKind.EXCLUSION, ((100.0, 100.0), (110.0, 100.0), (110.0, 110.0), (100.0, 110.0)))


def test_assignments_carry_the_zones_and_older_payloads_read():
    a = Assignment.of_route(vehicle="ugv1", plan_version=1, waypoints_xy=((0, 0), (1, 1)),
                   keep_out=tuple(KeepOut((FAR_BOX,)).to_json()), fence="rtl")
    b = Assignment.from_json(a.to_json())
    assert b.keep_out == a.keep_out and b.fence == "rtl"
    plain = Assignment.of_route(vehicle="ugv1", plan_version=1, waypoints_xy=((0, 0), (1, 1)))
    assert "keep_out" not in json.loads(plain.to_json()) and Assignment.from_json(plain.to_json()).fence == "off"


def test_a_scenario_keep_out_file_is_burnt_into_the_area_and_configures_the_fence(tmp_path):
    (tmp_path / "zones.json").write_text(json.dumps([{"kind": "exclusion",
                                                      "polygon": [[4, 4], [9, 4], [9, 9], [4, 9]]}]))
    base = {"map": "random-32-32-10", "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
            "planner": {"sensor_range_m": 5.0}, "vehicles": [{"id": "ugv1", "url": "udpin:127.0.0.1:14550"}]}
    sc = scenario_from_dict(dict(base, keep_out="zones.json", fence="rtl"), tmp_path)
    area, plain = sc.load_area(), scenario_from_dict(base, tmp_path).load_area()
    assert not area.free[area.cell_of(6.5, 6.5)] and (plain.free & ~area.free).sum() >= 16
    cfg = sc.coordinator_config()
    assert cfg.fence == "rtl" and len(cfg.keep_out.zones) == 1
    assert scenario_from_dict(base, tmp_path).coordinator_config().fence == "off"
    with pytest.raises(ScenarioError, match="fence = 'wall' must be"):
        scenario_from_dict(dict(base, keep_out="zones.json", fence="wall"), tmp_path)
    with pytest.raises(ScenarioError, match="keep_out: cannot read keep-out file"):
        scenario_from_dict(dict(base, keep_out="nowhere.json"), tmp_path).load_area()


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
    want = [(i.command, i.param1, i.x, i.y) for i in fence_items(keep_out, FRAME)]
    for v, (fence, rally, enabled) in got.items():
        assert [(i.command, i.param1, i.x, i.y) for i in fence] == want, v
        assert len(rally) == 1 and rally[0].command == 5100 and enabled == 1.0, v
    assert set(got) == {"ugv1", "ugv2"}
