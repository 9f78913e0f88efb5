"""fleet.closures: closing an area burns it into the coordinator's area with the rover's margin and
retargets what counts for coverage to what stays reachable; opening it again gives the cells back."""

from __future__ import annotations

import numpy as np

from fleet.closures import AreaClosures
from fleet.seen import SeenTracker
from mtusp.area import Area
from mtusp.zones import Zone, ZoneKind

WALL = Zone(ZoneKind.EXCLUSION, ((9.0, 0.0), (11.0, 0.0), (11.0, 10.0), (9.0, 10.0)))   # cuts the strip in two
BOX = Zone(ZoneKind.EXCLUSION, ((2.0, 2.0), (4.0, 2.0), (4.0, 4.0), (2.0, 4.0)))


def _strip():
    area = Area(np.ones((10, 20), dtype=bool), resolution=1.0, name="strip")
    return area, SeenTracker(area, 2.0, area.free.copy())


def test_a_closed_area_is_burnt_in_with_the_margin_and_cells_cut_off_no_longer_count():
    area, tracker = _strip()
    closures = AreaClosures(area, margin_m=0.5)
    closed = closures.apply([BOX], tracker, [(0.5, 0.5)])
    bare = AreaClosures(area, margin_m=0.0).apply([BOX], _strip()[1], [(0.5, 0.5)])
    assert (~bare.free).sum() == 4 and (~closed.free).sum() == 16   # the 2 m box, and with 0.5 m all round
    assert area.free.all()                                         # the scenario's area is left as it was
    assert tracker.area is closed and (tracker.target == closed.free).all()        # the rest is still reachable
    walled = closures.apply([WALL], tracker, [(0.5, 0.5)])
    assert not tracker.target[:, 12:].any() and tracker.target[:, :8].any()        # beyond the wall: unreachable
    assert walled.free[:, 12:].all()                                               # free, but out of reach


def test_opening_gives_the_first_target_back():
    area, tracker = _strip()
    first = tracker.target.copy()
    closures = AreaClosures(area, margin_m=0.5)
    closures.apply([WALL], tracker, [(0.5, 0.5)])
    reopened = closures.apply([], tracker, [(0.5, 0.5)])
    assert reopened is area and (tracker.target == first).all()
    assert (closures.first_target == first).all()
