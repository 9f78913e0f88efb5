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


@settings(max_examples=60, deadline=None)
@given(st.lists(st.booleans(), min_size=49, max_size=49), st.integers(0, 6), st.integers(0, 6),
       st.sampled_from([0.7, 1.0, 1.5, 2.2, 3.0, 4.5]))
def test_sight_from_a_cell_centre_by_the_template_matches_exact_geometry(cells, r0, c0, reach):
    """A viewer at a cell centre is judged by the precomputed sight template: it must agree,
    cell for cell, with the exact rule (within range centre to centre, segment free)."""
    free = np.array(cells, dtype=bool).reshape(7, 7)
    area = mtusp.from_array(free)
    seen = visible_from(area, area.cell_center(r0, c0), reach)
    u0, v0 = Fraction(2 * c0 + 1, 2), Fraction(2 * r0 + 1, 2)
    for r in range(7):
        for c in range(7):
            u1, v1 = Fraction(2 * c + 1, 2), Fraction(2 * r + 1, 2)
            want = (bool(free[r, c]) and (u1 - u0) ** 2 + (v1 - v0) ** 2 <= Fraction(reach) ** 2
                    and _brute_free(free, u0, v0, u1, v1))
            assert seen[r, c] == want, (r, c)


def test_seen_mask_is_the_same_whatever_the_viewers_are():
    """Cell-centre viewers (template) and off-centre ones (strip walk) give one union, in any order."""
    area = mtusp.random_area((30, 30), 0.25, seed=4)
    rng = np.random.default_rng(2)
    cells = np.argwhere(area.free)[rng.choice(int(area.free.sum()), 12, replace=False)]
    centres = np.array([area.cell_center(r, c) for r, c in cells], dtype=float)
    off = centres + rng.uniform(-0.3, 0.3, centres.shape)
    pts = np.concatenate([off[:6], centres[6:]])
    union = np.zeros(area.shape, dtype=bool)
    for p in pts:
        union |= visible_from(area, p, 6.0)
    assert np.array_equal(mtusp.seen_mask(area, pts, 6.0), union)
    assert np.array_equal(mtusp.seen_mask(area, pts[::-1], 6.0), union)


def test_compiled_segment_test_agrees_with_the_strip_rule():
    """``_free_many`` (compiled, segment by segment) against the cells :func:`_strip_cells` says each
    segment touches, on random grids, segments from one start and from many, either major axis."""
    from mtusp.visibility import _free_many, _strip_cells, padded_blocked

    rng = np.random.default_rng(11)
    for trial in range(40):
        free = rng.random((9, 12)) > 0.3
        blocked = padded_blocked(free)
        n = 60
        # on the lattice of quarter cells (borders and corners included) and anywhere
        pts = rng.integers(-4, 4 * 13, size=(n, 4)) / 4.0 if trial % 2 else rng.uniform(-1, 13, size=(n, 4))
        u0, v0, u1, v1 = pts.T
        # and along grid lines and corner-to-corner diagonals (where a strip touches three rows)
        k = rng.integers(0, 10, size=(n, 3)).astype(float)
        u0 = np.concatenate([u0, k[:, 0], k[:, 0]])
        v0 = np.concatenate([v0, k[:, 1], k[:, 1]])
        u1 = np.concatenate([u1, k[:, 0] + k[:, 2] + 1, k[:, 0] + k[:, 2] + 1])
        v1 = np.concatenate([v1, k[:, 1] + k[:, 2] + 1, k[:, 1]])
        for grid, (a0, b0, a1, b1) in ((blocked, (u0, v0, u1, v1)), (blocked.T, (v0, u0, v1, u1))):
            major = np.abs(a1 - a0) >= np.abs(b1 - b0)
            a0, b0, a1, b1 = a0[major], b0[major], a1[major], b1[major]
            r, c, touch = _strip_cells(a0, b0, a1, b1)
            hmax, wmax = grid.shape[0] - 2, grid.shape[1] - 2
            want = ~(grid[np.clip(r, -1, hmax) + 1, np.clip(c, -1, wmax) + 1] & touch).any(axis=(1, 2))
            assert (_free_many(grid, a0, b0, a1, b1) == want).all()
            s0, t0 = a0[:1], b0[:1]  # one start for all
            r, c, touch = _strip_cells(s0[0], t0[0], a1, b1)
            want = ~(grid[np.clip(r, -1, hmax) + 1, np.clip(c, -1, wmax) + 1] & touch).any(axis=(1, 2))
            keep = np.abs(a1 - s0[0]) >= np.abs(b1 - t0[0])
            assert (_free_many(grid, s0[0], t0[0], a1, b1)[keep] == want[keep]).all()
