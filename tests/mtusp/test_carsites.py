"""The places a car can stop to look (mtusp.carsites): reached and left, forward or with a cusp there."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mtusp.area import Area
from mtusp.carsites import _base_turn, _motions, car_sites, sites_for
from mtusp.vehicle import VehicleModel
from mtusp.viewpoints import build_views


def _room_with_a_pocket() -> Area:
    """A 12 x 12 m room (1 m cells) and a pocket one cell wide, 5 m deep, off its south wall."""
    free = np.zeros((20, 20), dtype=bool)
    free[1:13, 1:13] = True
    free[13:18, 6] = True
    return Area(free, 1.0)


def test_a_forward_car_cannot_stop_in_a_pocket_it_cannot_turn_in():
    area = _room_with_a_pocket()
    fwd = car_sites(area, area.free, 1.5, can_reverse=False)
    assert fwd.sites[5, 5] and fwd.through[5, 5]                  # the open room
    assert not fwd.sites[13:18, 6].any()                          # the pocket: in, but never out
    assert (fwd.sites == fwd.through).all()


def test_a_car_that_reverses_backs_out_of_the_pocket_at_a_cost():
    area = _room_with_a_pocket()
    rev = car_sites(area, area.free, 1.5, can_reverse=True)
    assert rev.sites[13:18, 6].all() and not rev.through[13:18, 6].any()
    pen = rev.penalties_m(np.array([[5, 5], [16, 6]]))
    assert pen[0] == 0.0 and pen[1] == pytest.approx(2 * 2.0 + math.pi * 1.5)


@pytest.mark.parametrize("radius_m, cell_m", [(1.5, 1.0), (1.0, 0.24), (0.3, 0.1), (2.0, 0.05)])
def test_every_motion_ends_on_a_cell_centre_and_turns_no_tighter_than_the_car(radius_m, cell_m):
    pts, a, b = _base_turn(radius_m, cell_m)
    assert np.allclose(pts[-1], (a, b))
    # the arc's radius (cells) from three of its points: at least the car's
    p, q, r = pts[0], pts[len(pts) // 4], pts[len(pts) // 2]
    side = [np.hypot(*(q - p)), np.hypot(*(r - q)), np.hypot(*(r - p))]
    area2 = abs((q - p)[0] * (r - p)[1] - (q - p)[1] * (r - p)[0])
    assert side[0] * side[1] * side[2] / (2 * area2) * cell_m >= radius_m * (1 - 1e-6)
    motions = _motions(radius_m, cell_m)
    assert len(motions) == 24                                      # 8 headings x straight, left, right
    assert {(h0, h1) for *_, h0, h1, _ in motions} == {(h, (h + t) % 8) for h in range(8) for t in (-1, 0, 1)}


def test_a_skid_rover_has_no_sites_and_a_cars_view_table_keeps_to_them():
    area = _room_with_a_pocket()
    assert sites_for(area, area.free, VehicleModel()) is None
    car = sites_for(area, area.free, VehicleModel(steering="car", turn_radius_m=1.5, can_reverse=False))
    table = build_views(area, area.free, 3.0, deadline=None, sites=car.sites)
    on_site = car.sites[table.cells[:, 0], table.cells[:, 1]]
    # the pocket's far end is seen from no site: it stays its own candidate (the plan then names it)
    assert on_site.sum() >= len(on_site) - 2 and not on_site[(table.cells[:, 1] == 6) & (table.cells[:, 0] >= 16)].all()
    assert table.dense.any(axis=0).all()                          # every target seen by some candidate



def test_a_forward_only_car_plan_is_verified_with_its_viewpoints_at_its_sites():
    import mtusp

    area = mtusp.load_map("random-32-32-10")
    car = VehicleModel(steering="car", turn_radius_m=1.0, can_reverse=False)
    result = mtusp.plan(area, [(1.0, 1.0)], 8.0, iterations=30, time_limit_s=None, seed=7, vehicle=car)
    assert result.report.ok, result.report.summary()
    sites = car_sites(result.area, result.area.free, 1.0, False).sites
    vp = result.plan.vehicles[0]
    assert not vp.reverse
    # off the sites only the candidates of the cells no site sees (here one; the shaping drove it, or
    # moved it where the car reaches it, mtusp.carrepair)
    cells = result.reuse.table.cells
    off = int((~sites[cells[:, 0], cells[:, 1]]).sum())
    assert off <= 2 and len(cells) > 100
    assert sum(not sites[result.area.cell_of(*p)] for p in vp.waypoints[list(vp.surveillance)]) <= off
    # a replan reuses the set-up only for the vehicle it was made for (its sites are the car's)
    seen_m = car.seen_range_m(8.0)
    assert result.reuse.fits(area, [(1.0, 1.0)], seen_m, car)
    assert not result.reuse.fits(area, [(1.0, 1.0)], seen_m, VehicleModel())
    assert not result.reuse.fits(area, [(1.0, 1.0)], seen_m, VehicleModel(steering="car", turn_radius_m=1.0))
