"""Keep-out zones burnt into the planning grid with the robot's radius and clearance."""

from __future__ import annotations

import numpy as np
import pytest

from mtusp.area import Area
from mtusp.keepout import blocked_by_keep_out, burn_keep_out
from mtusp.maps import load_map
from mtusp.zones import KeepOut, KeepOutError, Zone, ZoneKind

BOX = Zone(ZoneKind.EXCLUSION, ((4.0, 4.0), (6.0, 4.0), (6.0, 6.0), (4.0, 6.0)))


def test_cells_in_and_near_a_zone_are_blocked_and_the_rest_kept():
    area = Area(np.ones((10, 10), dtype=bool))
    burnt = burn_keep_out(area, KeepOut((BOX,)), margin_m=0.0)
    r, c = area.cell_of(5.0 - 0.5, 5.0 - 0.5)
    assert not burnt.free[r, c]                                  # inside
    assert burnt.free[area.cell_of(3.5, 5.0)]                  # its square only touches the zone
    assert int((~burnt.free).sum()) == 4
    wide = burn_keep_out(area, KeepOut((BOX,)), margin_m=1.0)
    assert not wide.free[area.cell_of(3.5, 5.0)] and wide.free[area.cell_of(2.5, 5.0)]
    assert int((~wide.free).sum()) == 16                           # the ring of cells within 1 m, corners too


def test_every_free_cell_keeps_the_margin_from_the_zone():
    area = Area(np.ones((40, 40), dtype=bool), resolution=0.5)
    ko = KeepOut((BOX, Zone(ZoneKind.INCLUSION, centre_m=(10.0, 10.0), radius_m=8.0)))
    burnt = burn_keep_out(area, ko, margin_m=0.5)
    x, y = area.cell_center(*np.nonzero(burnt.free))
    assert ko.allowed(x, y, 0.5 + 0.25).all()
    assert blocked_by_keep_out(area, ko, 0.5).sum() == (~burnt.free).sum()


def test_a_keep_out_that_leaves_nothing_is_refused():
    area = Area(np.ones((4, 4), dtype=bool))
    everything = Zone(ZoneKind.EXCLUSION, ((-1.0, -1.0), (5.0, -1.0), (5.0, 5.0), (-1.0, 5.0)))
    with pytest.raises(KeepOutError, match="no free cell"):
        burn_keep_out(area, KeepOut((everything,)))
    assert burn_keep_out(area, KeepOut()) is area


def test_load_map_burns_before_coarsening():
    ko = KeepOut((BOX,))
    fine = load_map("random:16x16:0.0:1", keep_out=ko, keep_out_margin_m=0.0)
    coarse = load_map("random:16x16:0.0:1", keep_out=ko, keep_out_margin_m=0.0, cell_m=2.0)
    assert int((~fine.free).sum()) == 4
    assert not coarse.free[coarse.cell_of(5.0, 5.0)] and int((~coarse.free).sum()) == 1
