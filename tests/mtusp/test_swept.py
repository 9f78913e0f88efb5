"""mtusp.swept: which chords are free, and how far points and chords stay from the blocked cells."""

import numpy as np
import pytest

from mtusp.swept import Clearance, chords_free, pairs_free
from mtusp.visibility import padded_blocked

FREE = np.ones((11, 15), dtype=bool)
FREE[5, 7] = False  # one blocked cell in the middle: its square is [7, 8] x [5, 6] in grid coordinates
# (beyond the map is blocked too: a point 0.5 from the border is 0.5 from an obstacle)


def test_chords_across_the_blocked_cell_are_not_free():
    blocked = padded_blocked(FREE)
    uv = np.array([[0.5, 5.5], [14.5, 5.5], [14.5, 0.5], [0.5, 0.5]])
    assert chords_free(blocked, uv).tolist() == [False, True, True]
    assert chords_free(blocked, uv[:1]).shape == (0,)
    assert pairs_free(blocked, uv[[0, 3]], uv[[1, 0]]).tolist() == [False, True]


def test_point_distances_to_the_nearest_blocked_square():
    cl = Clearance(FREE, 3.0)
    d = cl.points(np.array([[5.5, 5.5], [7.5, 3.5], [5.5, 7.5], [0.5, 0.5]]))
    assert d[0] == pytest.approx(1.5)   # 1.5 cells left of the square's edge u = 7
    assert d[1] == pytest.approx(1.5)   # above its edge v = 5
    assert d[2] == pytest.approx(np.hypot(1.5, 1.5))  # to its corner (7, 6)
    assert d[3] == pytest.approx(0.5)   # the border


def test_distances_are_capped_beyond_the_reach():
    cl = Clearance(np.ones((13, 13), dtype=bool), 2.0)
    assert cl.points(np.array([[6.5, 6.5]]))[0] == pytest.approx(3.0)  # reach + 1: nothing near
    d, obstacle, near = cl.chord(np.array([5.5, 5.5]), np.array([7.5, 7.5]))
    assert d == pytest.approx(3.0) and obstacle.tolist() == near.tolist() == [5.5, 5.5]


def test_a_chord_passing_the_blocked_cell_and_its_nearest_points():
    cl = Clearance(FREE, 3.0)
    d, obstacle, near = cl.chord(np.array([4.5, 4.0]), np.array([10.5, 4.0]))
    assert d == pytest.approx(1.0)
    assert 7.0 - 1e-9 <= obstacle[0] <= 8.0 + 1e-9 and obstacle[1] == pytest.approx(5.0)
    assert near[1] == pytest.approx(4.0) and 7.0 - 1e-9 <= near[0] <= 8.0 + 1e-9
