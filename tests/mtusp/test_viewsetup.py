"""mtusp.viewsetup: the default method's set-up (candidates, views, distances) and what a replan reuses."""

from __future__ import annotations

import math

import numpy as np
import pytest

import mtusp
from scipy.sparse.csgraph import dijkstra

from mtusp.grid import build_graph
from mtusp.viewsetup import (APART, CELLS_PER_SECOND, MIN_AFFORDABLE, coarse_factor, coarse_mask,
                             prepare_views)


@pytest.fixture(scope="module")
def area():
    free = np.ones((10, 14), dtype=bool)
    free[2:8, 6] = False
    return mtusp.from_array(free, resolution=0.5)


def test_the_set_up_is_coarsened_only_when_the_budget_cannot_hold_it():
    assert coarse_factor(10**9, None) == 1 and coarse_factor(10**9, math.inf) == 1
    assert coarse_factor(MIN_AFFORDABLE, 0.01) == 1                  # never coarser below MIN_AFFORDABLE cells
    for targets, seconds in [(10**6, 1.0), (4 * 10**6, 2.0), (250_001, 0.5)]:
        f = coarse_factor(targets, seconds)
        affordable = max(CELLS_PER_SECOND * seconds, MIN_AFFORDABLE)
        assert f > 1 and targets / f**2 <= affordable < targets / (f - 1) ** 2


def test_a_coarse_cell_is_marked_when_any_of_its_fine_cells_is(area):
    coarse = mtusp.coarsen(area, 2.0)                      # 2 m cells over 0.5 m ones: 4 x 4 fine cells each
    assert coarse.resolution == 2.0
    mask = np.zeros(area.shape, dtype=bool)
    mask[5, 9] = True                                      # fine row 5, column 9: coarse row 1, column 2
    out = coarse_mask(mask, area, coarse)
    assert out.shape == coarse.shape and out.sum() == 1 and out[1, 2]
    mask[9, 13] = True                                     # the ragged last cells (10 x 14 is no multiple of 4)
    assert coarse_mask(mask, area, coarse)[2, 3]


def test_the_candidate_distances_are_the_grid_paths_within_the_local_limit(area):
    reach = area.free.copy()
    vi = prepare_views(area, reach, 3.0, deadline=None)
    assert vi.dist.shape == (vi.table.n, vi.table.n) and np.allclose(vi.dist, vi.dist.T)
    assert np.all(np.diag(vi.dist) == 0.0) and not np.any(vi.dist == APART)   # one component
    graph = build_graph(area.free & reach, area.resolution)
    exact = dijkstra(graph.csr, indices=int(vi.nodes[0]))[vi.nodes]            # scipy's, not ours
    assert np.allclose(vi.dist[0], exact, atol=1e-4)                          # a small map: every row exact
    assert vi.near.shape[0] == vi.table.n and vi.view_limit is None


def test_an_instance_fits_only_the_map_range_and_starts_it_was_made_for(area):
    result = mtusp.plan(area, [(0.25, 0.25)], 3.0, iterations=5, seed=1, time_limit_s=None)
    vi = result.reuse
    assert vi is not None and vi.fits(area, [(0.25, 0.25), (6.75, 4.75)], 3.0)
    assert not vi.fits(area, [(0.25, 0.25)], 2.5)                             # another range
    assert not vi.fits(area, [(3.25, 2.25)], 3.0)                             # a start in the wall
    assert not vi.fits(area, [(99.0, 0.25)], 3.0)                             # off the map
    other = area.free.copy()
    other[0, 0] = False
    assert not vi.fits(mtusp.from_array(other, resolution=0.5), [(6.75, 4.75)], 3.0)


@pytest.mark.parametrize("finish_at_start", [False, True])
def test_a_head_start_lengthens_every_route_of_its_vehicle_by_itself_and_keeps_d_symmetric(finish_at_start):
    from mtusp.viewsetup import with_head_starts

    rng = np.random.default_rng(3)
    k, n = 6, 3
    base = rng.uniform(1.0, 9.0, size=(k + n + 1, k + n + 1))
    D = (base + base.T) / 2.0
    np.fill_diagonal(D, 0.0)
    D[-1, :] = D[:, -1] = 0.0                                   # the free end
    H = with_head_starts(D, k, (0.0, 5.0, 12.5), finish_at_start)
    assert np.allclose(H, H.T) and H is not D and with_head_starts(D, k, (0.0, 0.0, 0.0), finish_at_start) is D

    def length(M, v, stops):
        end = k + v if finish_at_start else k + n
        seq = [k + v, *stops, end]
        return sum(M[a, b] for a, b in zip(seq[:-1], seq[1:]))
    for v, head in enumerate((0.0, 5.0, 12.5)):
        for stops in ([], [2], [4, 0, 5], [1, 3]):
            assert length(H, v, stops) == pytest.approx(length(D, v, stops) + head)
    with pytest.raises(mtusp.PlanInputError, match="2 head starts for 3 vehicles"):
        with_head_starts(D, k, (1.0, 2.0), finish_at_start)
