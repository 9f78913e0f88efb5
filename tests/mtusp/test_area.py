"""The area's metric frame: cell centres, grid coordinates, refusals."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from mtusp.area import Area
from mtusp.errors import MapError, PlanInputError


def test_frame_by_hand():
    area = Area(np.ones((3, 4), dtype=bool), resolution=0.5, origin=(10.0, -2.0))
    assert area.extent == (10.0, 12.0, -2.0, -0.5)
    assert area.cell_center(0, 0) == (10.25, -0.75)  # row 0 is the top row
    assert area.cell_center(2, 3) == (11.75, -1.75)
    assert area.cell_of(10.01, -1.99) == (2, 0)
    with pytest.raises(PlanInputError, match=r"outside the map \[10, 12\] x \[-2, -0.5\] m"):
        area.cell_of(9.9, -1.0)


@settings(deadline=None)
@given(h=st.integers(1, 30), w=st.integers(1, 30), res=st.sampled_from([0.05, 0.5, 1.0, 2.5]),
       ox=st.floats(-100, 100), oy=st.floats(-100, 100), data=st.data())
def test_cell_centre_and_cell_of_agree(h, w, res, ox, oy, data):
    area = Area(np.ones((h, w), dtype=bool), resolution=res, origin=(ox, oy))
    r, c = data.draw(st.integers(0, h - 1)), data.draw(st.integers(0, w - 1))
    x, y = area.cell_center(r, c)
    assert area.cell_of(float(x), float(y)) == (r, c)
    u, v = area.to_grid(x, y)
    assert float(u) == pytest.approx(c + 0.5) and float(v) == pytest.approx(r + 0.5)


@pytest.mark.parametrize("free, message", [
    (np.ones(4, dtype=bool), "2-D"),
    (np.ones((2, 2), dtype=int), "boolean"),
    (np.ones((0, 3), dtype=bool), "non-empty"),
])
def test_bad_grids_are_refused(free, message):
    with pytest.raises(MapError, match=message):
        Area(free)


def test_bad_resolution_and_read_only_grid():
    with pytest.raises(MapError, match="resolution"):
        Area(np.ones((2, 2), dtype=bool), resolution=0.0)
    grid = np.ones((2, 2), dtype=bool)
    area = Area(grid)
    grid[0, 0] = False  # the area keeps its own copy
    assert area.free[0, 0]
    with pytest.raises(ValueError):
        area.free[0, 0] = False
