import numpy as np

import mtusp
import pytest

from fleet.errors import StartRefused
from fleet.replan import PlanRequest, checked_starts, make_plan, snap_start, start_allowance_m
from mtusp.params import PlanParams


def _area():
    free = np.ones((8, 10), dtype=bool)
    free[2:6, 4] = False
    return mtusp.from_array(free)


def test_snap_start_keeps_free_points_and_moves_others_to_the_nearest_free_centre():
    area = _area()
    assert snap_start(area, 1.2, 3.7) == (1.2, 3.7)
    x, y = snap_start(area, 4.6, 4.5)        # inside the wall column (col 4)
    r, c = area.cell_of(x, y)
    assert area.free[r, c] and (x, y) == (5.5, 4.5)
    x, y = snap_start(area, -3.0, 1.0)       # off the map
    assert area.free[area.cell_of(x, y)] and x == 0.5


def test_first_starts_outside_the_map_or_deep_in_an_obstacle_are_refused_naming_the_rover():
    area = _area()
    allowance = start_allowance_m(area)
    assert allowance == 1.0  # two waypoint radii (0.25 m) are less than a cell here
    starts = checked_starts(area, {"a": (1.2, 3.7), "b": (4.6, 4.5)}, allowance)  # b: 0.9 m into the wall
    assert starts == {"a": (1.2, 3.7), "b": (5.5, 4.5)}
    with pytest.raises(StartRefused) as err:
        checked_starts(area, {"a": (1.2, 3.7), "far": (-1100.0, 3.0)}, allowance)
    assert err.value.vehicles == ("far",)
    assert "far stands outside the map (at (-1100.0, 3.0) m, 1100.0 m beyond its edge" in str(err.value)
    assert "no rover was sent off" in str(err.value)
    wide = np.ones((8, 10), dtype=bool)
    wide[1:7, 2:8] = False
    with pytest.raises(StartRefused, match="mid stands on an obstacle"):
        checked_starts(mtusp.from_array(wide), {"mid": (5.0, 4.0)}, allowance)  # 2 m from free space


def test_replan_covers_only_the_unseen_cells_from_the_survivors_with_a_warm_start():
    area = _area()
    first = make_plan(area, PlanRequest(vehicle_ids=("a", "b"), starts_m=((0.5, 0.5), (9.5, 0.5)),
                                        params=PlanParams(sensor_range_m=3.0, alpha=1.0, time_limit_s=0.3, seed=1)))
    assert [v.id for v in first.plan.vehicles] == ["a", "b"]
    unseen = np.zeros(area.shape, dtype=bool)
    unseen[:, 6:] = area.free[:, 6:]
    again = make_plan(area, PlanRequest(vehicle_ids=("b",), starts_m=((9.4, 4.2),),
                                        params=PlanParams(sensor_range_m=3.0, alpha=1.0, time_limit_s=0.2, seed=1),
                                        unseen=unseen, warm_start=first.plan))
    (veh,) = again.plan.vehicles
    assert veh.id == "b" and tuple(veh.waypoints[0]) == (9.4, 4.2)
    seen = mtusp.seen_mask(area, veh.waypoints, 3.0)
    assert not (unseen & ~seen).any()
    assert again.wall_s > 0 and again.cover == ()  # the method views plans on viewpoints, not sets
    assert again.warm_started and not first.warm_started
    assert again.snapped_starts_m == ((9.4, 4.2),)


def test_a_sets_method_outcome_carries_its_cover_for_the_log():
    area = _area()
    out = make_plan(area, PlanRequest(vehicle_ids=("a",), starts_m=((0.5, 0.5),),
                                      params=PlanParams(sensor_range_m=3.0, method="tabu", time_limit_s=2.0, seed=1,
                                                        iterations=5)))
    covered = np.zeros(area.shape, dtype=bool)
    for q in out.cover:
        covered[q.r0:q.r1 + 1, q.c0:q.c1 + 1] = True
    assert len(out.cover) > 1 and covered[area.free].all() and not covered[~area.free].any()


def test_a_lost_rover_is_an_obstacle_of_the_replan_and_its_cells_are_blocked_only_there():
    from fleet.replan import blocked_area
    from mtusp.grid import reachable_from_points

    free = np.ones((9, 9), dtype=bool)
    area = mtusp.from_array(free)
    disc = (4.5, 4.5, 0.8)                     # a lost rover in the middle cell, 0.8 m with its margins
    blocked = blocked_area(area, [disc])
    assert blocked is blocked_area(area, [disc])          # the same set: the same area (its set-up reused)
    assert blocked_area(area, []) is area
    gone = np.argwhere(area.free & ~blocked.free)
    assert {tuple(rc) for rc in gone} == {(r, c) for r in (3, 4, 5) for c in (3, 4, 5)}   # touched by the disc
    unseen = reachable_from_points(area, [(0.5, 0.5)])
    out = make_plan(area, PlanRequest(vehicle_ids=("a", "b"), starts_m=((0.5, 0.5), (8.5, 8.5)),
                                      params=PlanParams(sensor_range_m=3.0, alpha=1.0, time_limit_s=1.0, seed=1,
                                                        iterations=50), unseen=unseen, blocked_m=(disc,)))
    radius = mtusp.VehicleModel().robot_radius_m
    for vp in out.plan.vehicles:            # sampled along every leg: no body within the disc
        pts = np.asarray(vp.waypoints, dtype=float)
        for a, b in zip(pts[:-1], pts[1:]):
            for t in np.linspace(0.0, 1.0, 20):
                p = a + t * (b - a)
                assert np.hypot(*(p - disc[:2])) - radius >= disc[2], (vp.id, p)


def test_a_replan_keeps_the_survivors_bodies_the_separation_from_a_lost_rovers_body():
    from fleet.replan import lost_rover_disc_m
    from mtusp.grid import reachable_from_points

    body, separation, margin = 0.3, 0.3, 0.2         # the mock rovers' discs, the default separation
    model = mtusp.VehicleModel(robot_radius_m=body)
    area = mtusp.from_array(np.ones((7, 16), dtype=bool))   # a 7 m hall, a lost rover standing in its middle
    dead = (7.3, 3.6)
    disc = (*dead, lost_rover_disc_m(body, separation, margin, model))
    assert disc[2] >= 2 * body + separation + margin        # the survivor's own body counts
    unseen = reachable_from_points(area, [(0.5, 3.5)])
    out = make_plan(area, PlanRequest(vehicle_ids=("a",), starts_m=((0.5, 3.5),),
                                      params=PlanParams(sensor_range_m=2.0, alpha=1.0, time_limit_s=1.0, seed=1,
                                                        iterations=50, vehicle=model), unseen=unseen, blocked_m=(disc,)))
    pts = np.asarray(out.plan.vehicles[0].waypoints, dtype=float)
    assert pts[:, 0].max() > 12.0                            # it drove past the lost rover
    for a, b in zip(pts[:-1], pts[1:]):                      # sampled along every leg of the shaped path
        for t in np.linspace(0.0, 1.0, 40):
            p = a + t * (b - a)
            gap = np.hypot(*(p - np.asarray(dead))) - 2 * body
            assert gap >= separation + margin, (p, gap)
