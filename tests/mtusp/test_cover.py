"""The maximal convex cover (Algorithm 2) and the disjoint partition, as contracts."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import mtusp
from mtusp.cover import disjoint_cover, is_maximal, maximal_cover
from mtusp.grid import variable_grid


def _check_cover(free, targets, cover, sensor_range, maximal=True):
    count = cover.count(free.shape)
    assert (count[targets] > 0).all(), "a target cell is not covered"
    for q in cover.rects:
        assert free[q.r0:q.r1 + 1, q.c0:q.c1 + 1].all(), f"{q} holds an obstacle"
        if math.isfinite(sensor_range):
            assert q.diameter_cells() <= sensor_range + 1e-9, f"{q} is wider than R"
        if maximal:
            assert is_maximal(free, q, sensor_range, 1.0), f"{q} could grow"


maps = st.builds(lambda cells, w: np.array(cells[: (len(cells) // w) * w], dtype=bool).reshape(-1, w),
                 st.lists(st.booleans(), min_size=4, max_size=144), st.integers(2, 12))


@settings(max_examples=120, deadline=None)
@given(maps, st.sampled_from([1.0, 2.5, 4.0, math.inf]))
def test_maximal_cover_covers_with_maximal_free_rectangles(free, sensor_range):
    for prune in (False, True):
        cover = maximal_cover(free, free, sensor_range, 1.0, prune=prune)
        _check_cover(free, free, cover, sensor_range)


@settings(max_examples=60, deadline=None)
@given(maps, st.sampled_from([1.5, 3.0, math.inf]))
def test_disjoint_cover_is_a_partition(free, sensor_range):
    cover = disjoint_cover(free, free, sensor_range, 1.0)
    _check_cover(free, free, cover, sensor_range, maximal=False)
    assert cover.count(free.shape).max(initial=0) <= 1


def test_variable_grid_merges_identical_rows_and_columns():
    hall = np.ones((40, 30), dtype=bool)
    hall[10:12, 5:25] = False
    vg = variable_grid(hall)
    assert vg.shape == (3, 3)
    cover = maximal_cover(hall, hall, math.inf, 1.0)
    assert len(cover) == 4  # above, below, left and right of the shelf


def test_cross_is_covered_by_two_overlapping_bars(data_dir):
    area = mtusp.read_map(data_dir / "cross.map")
    cover = maximal_cover(area.free, area.free, math.inf, 1.0)
    assert sorted((q.r0, q.r1, q.c0, q.c1) for q in cover.rects) == [(0, 10, 4, 6), (4, 6, 0, 10)]
    parts = disjoint_cover(area.free, area.free, math.inf, 1.0)
    assert len(parts) == 3
