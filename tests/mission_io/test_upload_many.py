"""mission_io.upload_many: several vehicles at once, one thread each, against the mock rover."""

from __future__ import annotations

import pytest

from fleet.mock import MockFleet, RoverSpec
from mission_io.errors import MissionInputError
from mission_io.items import Mission, Waypoint
from mission_io.link import MavLink
from mission_io.protocol import download_mission
from mission_io.upload_many import VehicleTarget, parse_vehicle, upload_fleet

HOME = dict(home_lat_deg=47.0, home_lon_deg=8.0)
FAST = dict(timeout_s=0.3, retries=3)


def _mission(n: int, flavour: str, vid: str = "ugv1", shift: float = 0.0) -> Mission:
    return Mission.from_waypoints(vid, [Waypoint(47.0 + 1e-5 * i + shift, 8.0 + 2e-5 * i, 0.0, 2.0 if i == 0 else None)
                                        for i in range(n)], flavour)


def test_three_rovers_at_once_each_gets_its_own_mission():
    specs = [RoverSpec(sysid=s, flavour=f, **HOME) for s, f in ((1, "ardupilot"), (2, "px4"), (3, "ardupilot"))]
    with MockFleet.spawn(specs) as fleet:
        missions = {f"ugv{r.sysid}": _mission(20 + r.sysid, "ardupilot", f"ugv{r.sysid}", shift=r.sysid * 1e-3)
                    for r in fleet.rovers}
        targets = [VehicleTarget(f"ugv{r.sysid}", r.url) for r in fleet.rovers]
        outcomes = upload_fleet(missions, targets, match_flavour=True, heartbeat_timeout_s=5.0, **FAST)
        assert [o.ok for o in outcomes.values()] == [True, True, True], [str(o.error) for o in outcomes.values()]
        assert [o.sysid for o in outcomes.values()] == [1, 2, 3]
        for r in fleet.rovers:
            with MavLink(r.url) as link:
                link.wait_heartbeat(r.sysid, 5.0)
                back = download_mission(link, r.sysid, **FAST)
            assert back.flavour == r.spec.flavour
            # rover 2 is PX4: the mission was re-encoded without a home item
            assert back.waypoints and len(back.waypoints) == 20 + r.sysid
            assert back.waypoints[0].latitude_deg == pytest.approx(47.0 + r.sysid * 1e-3)


def test_rovers_sharing_one_port_are_addressed_by_system_id():
    specs = [RoverSpec(sysid=s, **HOME) for s in (4, 5)]
    with MockFleet.spawn(specs, shared_port=True) as fleet:
        url = fleet.rovers[0].url
        missions = {"a": _mission(8, "ardupilot", "a"), "b": _mission(9, "ardupilot", "b", shift=1e-3)}
        outcomes = upload_fleet(missions, [VehicleTarget("a", url, 4), VehicleTarget("b", url, 5)],
                                heartbeat_timeout_s=5.0, **FAST)
        assert all(o.ok for o in outcomes.values()), [str(o.error) for o in outcomes.values()]
        # home + DO_CHANGE_SPEED + the waypoints
        assert outcomes["a"].result.items == 10 and outcomes["b"].result.items == 11


def test_vehicles_are_id_url_or_id_url_sysid_and_each_once():
    assert parse_vehicle("ugv1=udpout:127.0.0.1:14550#3") == VehicleTarget("ugv1", "udpout:127.0.0.1:14550", 3)
    assert parse_vehicle("ugv2=tcp:127.0.0.1:5760").sysid is None
    with pytest.raises(MissionInputError, match="is not ID=URL"):
        parse_vehicle("ugv1")
    with pytest.raises(MissionInputError, match="system id '300' is not 1..255"):
        parse_vehicle("ugv1=udpout:127.0.0.1:1#300")
    with pytest.raises(MissionInputError, match="named twice"):
        upload_fleet({"a": _mission(3, "px4", "a")}, [VehicleTarget("a", "udpout:127.0.0.1:1")] * 2)
    with pytest.raises(MissionInputError, match="no mission in the plan for vehicle"):
        upload_fleet({"a": _mission(3, "px4", "a")}, [VehicleTarget("b", "udpout:127.0.0.1:1")])
