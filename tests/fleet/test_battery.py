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


def test_a_rovers_cap_on_a_replan_keeps_the_way_back_and_the_reserve():
    w = BatteryWatch(BatteryConfig(reserve_pct=10.0, default_pct_per_m=0.2, safety=1.0, detour=1.0))
    w.check({"ugv1": _st(0.0, 100.0)})
    w.check({"ugv1": _st(20.0, 80.0)})                        # measured 1 %/m, 20 m from its start
    (v, share), = w.shares(["ugv1", "ugv9"]).items()
    # a route of L ends at most 20 + L from the start: L + (20 + L) <= 80 - 10 at 1 %/m
    assert v == "ugv1" and share.cap_m == 25.0 and share.per_m == 1.0
    w.sent.add("ugv1")
    assert w.shares(["ugv1"]) == {}                           # sent home: no share


def test_plan_within_caps_shortens_a_capped_rovers_route_by_head_starts():
    """The real planner on random-32-32-10, three rovers; the third may drive 15 m (its battery): plans are
    made again with its excess as a head start until its route is within that, the others taking more."""
    import mtusp
    from fleet.battery import Share, plan_within_caps
    from fleet.replan import PlanRequest, make_plan
    from mtusp.params import PlanParams

    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    ids = ("ugv1", "ugv2", "ugv3")
    starts = ((0.5, 0.5), (31.5, 0.5), (31.5, 31.5))
    asked = []

    def plan(heads):
        asked.append(heads)
        params = PlanParams(sensor_range_m=8.0, iterations=150, time_limit_s=None, seed=1, head_starts_m=heads)
        return make_plan(area, PlanRequest(vehicle_ids=ids, starts_m=starts, params=params))
    free = {p.id: p.length_m for p in plan(None).plan.vehicles}
    assert free["ugv3"] > 25.0, free
    outcome, over = plan_within_caps(plan, ids, {"ugv3": Share(cap_m=15.0, pct=30.0, per_m=1.0)})
    capped = {p.id: p.length_m for p in outcome.plan.vehicles}
    assert over == {} and capped["ugv3"] <= 15.0 < free["ugv3"], (free, capped, asked)
    assert asked[1] is None and asked[2][:2] == (0.0, 0.0) and asked[2][2] > 0.0     # only ugv3 got a head start
    assert max(capped.values()) >= max(free.values())                                # the others took more


def _replan_share(area, tmp_path, battery_s: float):
    """A run of three mock rovers, ugv3 killed a third of the way: the run, ugv2's route in the replan of
    ugv3's work and its cap then (None, None: ugv2 was sent home instead)."""
    with fleet_run(area, tmp_path, spec_kw={"ugv2": {"battery_s": battery_s}},
                   battery=BatteryConfig(measure_after_m=5.0)) as run:   # measured by the replan
        run.when_reached("ugv3", 0.3, lambda: run.kill("ugv3"))
        result = run.survey.run()
        coordinator = run.survey.coordinator
    replans = [r for r in result.replans if "ugv3" in r.lost and "ugv2" in r.survivors]
    if not replans:
        return result, None, None
    plan = next(p.plan for p in coordinator.plans if p.version == replans[0].version)
    return result, plan.vehicle_plan("ugv2").length_m, coordinator.battery_caps[replans[0].version].get("ugv2")


def test_a_rover_at_low_battery_gets_a_shorter_share_of_a_replan_never_beyond_its_reserve(area, tmp_path):  # noqa: F811
    """The same run twice, ugv2's battery full (an hour of driving) and small (200 s of driving): the replan
    after ugv3's loss keeps the low one within its cap (below the full one's); or, where no plan
    leaves it within, sends it home (cause battery) instead of handing it a route beyond its reserve."""
    full, full_m, full_cap = _replan_share(area, tmp_path / "full", 3600.0)
    low, low_m, low_cap = _replan_share(area, tmp_path / "low", 200.0)
    assert full.outcome == "complete" and low.outcome == "complete", (full.message, low.message)
    losses = {l.vehicle: l for l in low.losses}
    if low_m is None:
        assert losses["ugv2"].cause == "battery" and "its share of the replan" in losses["ugv2"].detail, losses
    else:
        # within its cap, which is below the full one's; that the cap shortens a route against the same
        # instance uncapped is test_plan_within_caps_...: two runs' replans start from different places
        assert low_m <= low_cap < full_cap, (low_m, low_cap, full_m, full_cap)
    print(f"\nugv2's share of the replan: {full_m:.1f} m at full battery (cap {full_cap:.1f} m), "
          f"{low_m} m at low battery (cap {low_cap} m); ugv2 lost: {losses.get('ugv2')}")
