"""The run's fence: a scenario's keep-out zones burnt into the area and carried by every assignment;
the bridge's FenceKeeper (fleet.fencing) puts them on a mock rover as its fence and the first start as
its rally point, once, and again only when the zones or the action change (read back over MAVLink).
Every bridge of a whole run doing so before the start: tests/app/test_fencing.py."""

from __future__ import annotations

import json

import pytest

from fleet.errors import ScenarioError
from fleet.fencing import FenceKeeper
from fleet.records import Assignment
from fleet.scenario import scenario_from_dict
from mission_io.fence import MISSION_TYPE_FENCE, MISSION_TYPE_RALLY, download_items, fence_items
from mission_io.geodesy import GeoFrame
from mission_io.link import MavLink
from mission_io.params import VehicleParams
from mtusp.zones import KeepOut, Zone, ZoneKind

FRAME = GeoFrame(47.397742, 8.545594, 488.0)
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


def test_the_keeper_puts_the_fence_up_once_and_again_only_when_zones_or_action_change():
    from fleet.mock import MockFleet, RoverSpec

    zones = tuple(KeepOut((FAR_BOX,)).to_json())
    near = Zone(ZoneKind.EXCLUSION, ((20.0, 20.0), (30.0, 20.0), (30.0, 30.0), (20.0, 30.0)))

    def assigned(start, keep_out=zones, fence="hold"):
        return Assignment.of_route(vehicle="ugv1", plan_version=1, waypoints_xy=(start, (5.0, 5.0)),
                                   keep_out=keep_out, fence=fence)

    lat, lon, alt = FRAME.to_wgs84(1.0, 2.0)
    keeper = FenceKeeper()
    with MockFleet.spawn([RoverSpec(sysid=1, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt)]) as fleet:
        with MavLink(fleet.rovers[0].url) as link:
            link.wait_heartbeat(1, timeout=5.0)

            def ensure(a):
                return keeper.ensure(link, 1, a, FRAME, vehicle="ugv1", timeout_s=0.5)

            def fence_and_action():
                kw = dict(vehicle="ugv1", timeout_s=0.5, retries=4)
                fence = download_items(link, 1, MISSION_TYPE_FENCE, **kw)
                (rally,) = download_items(link, 1, MISSION_TYPE_RALLY, **kw)
                action = VehicleParams(link, 1, timeout_s=0.5, retries=4).get("FENCE_ACTION")
                return [(i.command, i.x, i.y) for i in fence], (rally.x, rally.y), action

            assert ensure(assigned((1.0, 2.0), fence="off")) == "" and keeper.rally_m is None   # off: nothing
            first = ensure(assigned((1.0, 2.0)))
            assert first.startswith("ugv1: fence of 4 items and 1 rally point(s)") and keeper.summary == first
            assert ensure(assigned((3.0, 3.0))) == ""                  # the same zones and action: not again
            fence, rally, action = fence_and_action()
            lat, lon, _ = FRAME.to_wgs84(1.0, 2.0)                      # the first start, kept as the rally
            assert fence == [(i.command, i.x, i.y) for i in fence_items(KeepOut((FAR_BOX,)), FRAME)]
            assert rally == (round(lat * 1e7), round(lon * 1e7)) and action == 2
            assert "FENCE_ACTION RTL" in ensure(assigned((3.0, 3.0), fence="rtl"))   # the action changed
            assert fence_and_action()[2] == 1
            both = tuple(KeepOut((FAR_BOX, near)).to_json())
            assert "fence of 8 items" in ensure(assigned((3.0, 3.0), keep_out=both, fence="rtl"))  # zones changed
            assert len(fence_and_action()[0]) == 8 and fence_and_action()[1] == rally
