"""The line-of-sight rule against an exact brute force, and the plan check."""

import math
from fractions import Fraction

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import mtusp
from mtusp.visibility import free_segments, visible_from


def _touches(u0, v0, u1, v1, c, r) -> bool:
    """Exact: does the closed segment meet the closed square [c, c+1] x [r, r+1]? (Liang-Barsky on fractions)"""
    t0, t1 = Fraction(0), Fraction(1)
    du, dv = u1 - u0, v1 - v0
    for p, q in ((-du, u0 - c), (du, c + 1 - u0), (-dv, v0 - r), (dv, r + 1 - v0)):
        if p == 0:
            if q < 0:
                return False
        else:
            t = Fraction(q) / p
            if p < 0:
                t0 = max(t0, t)
            else:
                t1 = min(t1, t)
    return t0 <= t1


def _brute_free(free, u0, v0, u1, v1) -> bool:
    h, w = free.shape
    for r in range(-1, h + 1):
        for c in range(-1, w + 1):
            inside = 0 <= r < h and 0 <= c < w
            if (not inside or not free[r, c]) and _touches(u0, v0, u1, v1, c, r):
                return False
    return True


coord = st.integers(min_value=0, max_value=48).map(lambda k: Fraction(k, 8))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.booleans(), min_size=36, max_size=36), coord, coord, coord, coord)
def test_segment_rule_matches_exact_geometry(cells, u0, v0, u1, v1):
    free = np.array(cells, dtype=bool).reshape(6, 6)
    got = free_segments(free, float(u0), float(v0), [float(u1)], [float(v1)])[0]
    assert got == _brute_free(free, u0, v0, u1, v1)


def test_diagonal_squeeze_and_corner_graze_are_blocked():
    free = np.ones((4, 4), dtype=bool)
    free[1, 1] = free[2, 2] = False
    area = mtusp.from_array(free)
    # between the two diagonal obstacles, through their shared corner
    assert not mtusp.segment_free(area, area.cell_center(1, 2), area.cell_center(2, 1))
    # along a free row
    assert mtusp.segment_free(area, area.cell_center(0, 0), area.cell_center(0, 3))


def test_visible_from_respects_range_and_walls():
    free = np.ones((9, 9), dtype=bool)
    free[:, 4] = False  # a wall down the middle
    area = mtusp.from_array(free)
    p = area.cell_center(4, 1)
    seen = visible_from(area, p, 3.0)
    assert seen[4, 1] and seen[4, 3] and not seen[4, 5]          # the wall blocks
    assert seen[4, 0] and not seen[0, 1]  # (0, 1) is 4 cells away, beyond R = 3
    assert seen.sum() == len([1 for r in range(9) for c in range(4) if (r - 4) ** 2 + (c - 1) ** 2 <= 9])


def test_verify_reports_missed_cells_and_blocked_segments():
    free = np.ones((5, 5), dtype=bool)
    free[2, 1:4] = False
    area = mtusp.from_array(free)
    targets = area.free.copy()
    bad = {"ugv1": np.array([area.cell_center(0, 2), area.cell_center(4, 2)])}  # straight through the wall
    report = mtusp.verify(area, bad, np.inf, targets)
    assert not report.ok and report.blocked_segments == (("ugv1", 0),)
    lonely = {"ugv1": np.array([area.cell_center(0, 0)])}
    report = mtusp.verify(area, lonely, 1.0, targets)
    assert not report.ok and report.covered_cells == 3 and report.coverage < 1


def test_open_strip_with_infinite_range_sees_everything_from_every_cell():
    """Regression: long segments in a wide, flat map indexed the padded grid far out of range."""
    area = mtusp.random_area((4, 10), 0.0, seed=1)
    for r, c in np.argwhere(area.free):
        x, y = area.cell_center(r, c)
        assert visible_from(area, (float(x), float(y)), math.inf).all()
