"""fleet.adoption: adopting a plan gives every vehicle in it its part of that version, and publishes
and records the plan once."""

from __future__ import annotations

import json

import numpy as np

from fleet.coordinator import Coordinator, CoordinatorConfig
from fleet.events import PlanMade
from fleet.replan import PlanRequest, given_plan
from fleet.variants import PlanReason
from fleet.zconfig import ZenohSettings
from mtusp.params import PlanParams
from mtusp.area import Area
from mtusp.document import Plan, PlanStats, VehiclePlan
from mtusp.vehicle import VehicleModel

MODEL = VehicleModel(speed_m_s=1.5)


def _plan() -> Plan:
    return Plan(vehicles=(VehiclePlan(id="ugv1", waypoints=[(0.5, 0.5), (4.5, 0.5)], surveillance=(1,)),
                          VehiclePlan(id="ugv2", waypoints=[(0.5, 4.5), (4.5, 4.5), (4.5, 2.5)])),
                sensor_range_m=2.0, alpha=1.0, vehicle=MODEL,
                stats=PlanStats(sets=0, elapsed_s=0.0, iterations=0, seed=1))


def test_an_adopted_plan_is_every_vehicles_assignment_of_its_version_and_published_once():
    area = Area(np.ones((6, 6), dtype=bool), resolution=1.0, name="square")
    c = Coordinator(area, ("ugv1", "ugv2"), CoordinatorConfig(sensor_range_m=2.0, vehicle_model=MODEL),
                    ZenohSettings(mode="client", connect=("tcp/127.0.0.1:9",)))
    events = []
    c.bus.subscribe(events.append)
    plan = _plan()
    request = PlanRequest(vehicle_ids=("ugv1", "ugv2"), starts_m=((0.5, 0.5), (0.5, 4.5)),
                          params=PlanParams(sensor_range_m=2.0, alpha=1.0, time_limit_s=1.0, seed=1))
    c._adopt(given_plan(plan, request), PlanReason.INITIAL)
    assert c.version == 1 and [(r.version, r.reason, r.plan) for r in c.plans] == [(1, "initial", plan)]
    a1, a2 = (c._vehicles[v].assignment for v in ("ugv1", "ugv2"))
    assert (a1.vehicle, a1.plan_version, a1.waypoints_xy, a1.surveillance) == ("ugv1", 1, ((0.5, 0.5), (4.5, 0.5)),
                                                                                (1,))
    assert a2.waypoints_xy[-1] == (4.5, 2.5) and a2.start and a2.reason == "initial"
    assert a1.document is plan and a2.document is plan and a1.vehicle_model == MODEL   # one plan in memory
    assert [r.plan for r in c.plans] == [plan] and c.plans[0].plan is plan
    made = [e for e in events if isinstance(e, PlanMade)]
    assert [(e.version, e.vehicles, e.makespan) for e in made] == [(1, ("ugv1", "ugv2"), plan.makespan_m)]
    published = json.loads(c.link._current_plan)
    assert published["version"] == 1 and published["plan"]["stats"]["version"] == 1
    assert Plan.from_json(published["plan"]).vehicle == MODEL
