"""A viewpoint a forward-only car cannot reach is moved to one that sees the same cells (mtusp.carrepair)."""

from __future__ import annotations

import numpy as np

from mtusp.area import Area
from mtusp.drivable import check_driven
from mtusp.drivestage import drive_paths
from mtusp.document import VehiclePlan
from mtusp.vehicle import VehicleModel
from mtusp.visibility import seen_mask

CAR = VehicleModel(steering="car", turn_radius_m=1.0, clearance_m=0.0, can_reverse=False)
RANGE_M = 4.0


def _hall_with_an_alcove():
    """A 12 x 4 m hall (0.1 m cells) and a 1.2 m wide, 1.5 m deep alcove in its north wall; a path from
    the west end to a viewpoint deep in the alcove and on to the east end."""
    free = np.zeros((60, 120), dtype=bool)
    free[15:55, 2:118] = True          # the hall: y 0.5..4.5
    free[0:15, 54:66] = True           # the alcove: x 5.4..6.6, y 4.5..6.0
    area = Area(free, 0.1)
    vp = VehiclePlan(id="ugv1", waypoints=np.array([[1.0, 2.5], [6.0, 5.8], [11.0, 2.5]]), surveillance=(1,))
    return area, vp


def test_the_alcove_viewpoint_moves_to_its_mouth_and_still_sees_the_alcove():
    area, vp = _hall_with_an_alcove()
    plain, und = drive_paths(area, (vp,), CAR)
    assert und                                               # a forward car cannot get in and out
    moved, und = drive_paths(area, (vp,), CAR, RANGE_M)
    assert not und
    out = moved[0]
    report = check_driven(area, {"ugv1": out.waypoints}, CAR, und)
    assert report.ok, report.summary()
    new_view = out.waypoints[out.surveillance[0]]
    assert not np.allclose(new_view, vp.waypoints[1]) and new_view[1] < 5.0
    # every cell the old path saw is seen by the new one
    before = seen_mask(area, vp.waypoints, RANGE_M)
    after = seen_mask(area, out.waypoints, RANGE_M)
    assert not (before & ~after).any()
