import numpy as np

import mtusp
from fleet.replan import PlanRequest, make_plan, snap_start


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


def test_replan_covers_only_the_unseen_cells_from_the_survivors_with_a_warm_start():
    area = _area()
    first = make_plan(area, PlanRequest(vehicle_ids=("a", "b"), starts_m=((0.5, 0.5), (9.5, 0.5)), sensor_range_m=3.0,
                                        alpha=1.0, time_limit_s=0.3, seed=1))
    assert [v.id for v in first.plan.vehicles] == ["a", "b"]
    unseen = np.zeros(area.shape, dtype=bool)
    unseen[:, 6:] = area.free[:, 6:]
    again = make_plan(area, PlanRequest(vehicle_ids=("b",), starts_m=((9.4, 4.2),), sensor_range_m=3.0, alpha=1.0,
                                        time_limit_s=0.2, seed=1, unseen=unseen, warm_start=first.plan))
    (veh,) = again.plan.vehicles
    assert veh.id == "b" and tuple(veh.waypoints[0]) == (9.4, 4.2)
    seen = mtusp.seen_mask(area, veh.waypoints, 3.0)
    assert not (unseen & ~seen).any()
    assert again.wall_s > 0 and again.cover is not None
    assert again.warm_started and not first.warm_started
    assert again.snapped_starts_m == ((9.4, 4.2),)
