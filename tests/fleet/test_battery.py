"""The battery reserve: the energy-per-metre model (fleet.battery) and, end to end on mock rovers, a
rover with a small battery sent home when it reaches its reserve (cause battery), the others
finishing its work."""

from __future__ import annotations

from fleet.battery import BatteryConfig, BatteryWatch
from fleet.events import VehicleLost
from fleet.records import VehicleStatus
from tests.app.test_fleet_loop import area, fleet_run  # noqa: F401  (the fixture)


def _st(x: float, pct: float) -> VehicleStatus:
    return VehicleStatus(vehicle="ugv1", sysid=1, time_ns=1, x_m=x, y_m=0.0, battery_remaining_pct=pct)


def test_reserve_is_the_way_home_at_the_measured_rate_plus_the_margin():
    w = BatteryWatch(BatteryConfig(reserve_pct=10.0, default_pct_per_m=0.2, safety=1.0, detour=1.0))
    assert w.check({"ugv1": _st(0.0, 100.0)}) == []
    assert w.check({"ugv1": _st(5.0, 99.5)}) == []            # 5 m: the default rate, need 10 + 1 %
    assert w.check({"ugv1": _st(20.0, 80.0)}) == []           # measured 1 %/m: need 10 + 20 = 30 %
    (v, why), = w.check({"ugv1": _st(30.0, 39.0)})             # 61 % over 30 m: need 10 + 30 x 2.03
    assert v == "ugv1" and why.startswith("battery 39 % <= reserve 71.0 %"), why
    assert w.check({"ugv1": _st(31.0, 38.0)}) == []           # sent once
    assert BatteryWatch(BatteryConfig(enabled=False)).check({"ugv1": _st(0.0, 1.0)}) == []


def test_a_rover_at_its_reserve_is_sent_home_and_the_others_finish(area, tmp_path):  # noqa: F811
    with fleet_run(area, tmp_path, spec_kw={"ugv2": {"battery_s": 40.0}}) as run:
        result = run.survey.run()
    assert result.outcome == "complete", result.message
    assert [(l.vehicle, l.cause) for l in result.losses] == [("ugv2", "battery")]
    (lost,) = run.kinds(VehicleLost)
    assert lost.detail.startswith("battery ") and "reserve" in lost.detail, lost.detail
    assert result.replans and result.replans[0].survivors == ("ugv1", "ugv3")
