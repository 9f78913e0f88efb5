"""Shortest-path distances: the oracle against an independent Dijkstra on tiny grids."""

import heapq
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import mtusp
from mtusp.cover import maximal_cover
from mtusp.distances import DistanceOracle, candidates, grid_path
from mtusp.grid import build_graph
from tests.mtusp.moves import legal_moves


def _dijkstra(free: np.ndarray, src: tuple[int, int]) -> dict[tuple[int, int], float]:
    """Textbook Dijkstra over the movement rule (:func:`tests.mtusp.moves.legal_moves`)."""
    dist = {src: 0.0}
    heap = [(0.0, src)]
    while heap:
        d, (r, c) = heapq.heappop(heap)
        if d > dist[(r, c)]:
            continue
        for r2, c2, length in legal_moves(free, r, c):
            nd = d + length
            if nd < dist.get((r2, c2), math.inf):
                dist[(r2, c2)] = nd
                heapq.heappush(heap, (nd, (r2, c2)))
    return dist


def _setup(area, limit):
    free = area.free
    cover = maximal_cover(free, free, 2.0, area.resolution)
    cand = candidates(cover, [])
    return cand, DistanceOracle(build_graph(free, area.resolution), cand, limit, workers=1, hubs=4)


def test_by_hand_around_a_wall():
    free = np.array([[True, True, True],
                     [False, False, True],
                     [True, True, True]])
    # every diagonal here would cut the wall's corner: the way round is six straight moves
    assert _dijkstra(free, (0, 0))[(2, 0)] == pytest.approx(6.0)
    cand, oracle = _setup(mtusp.from_array(free), math.inf)
    cells = [tuple(c) for c in cand.cells]
    assert float(oracle.D[cells.index((0, 0)), cells.index((2, 0))]) == pytest.approx(6.0)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 1000), density=st.floats(0.0, 0.35))
def test_exact_oracle_equals_dijkstra(seed, density):
    area = mtusp.random_area((7, 8), density, seed=seed)
    if area.free.sum() < 2:
        return
    cand, oracle = _setup(area, math.inf)
    assert oracle.complete
    for k, cell in enumerate(map(tuple, cand.cells)):
        ref = _dijkstra(area.free, cell)
        for j, other in enumerate(map(tuple, cand.cells)):
            assert float(oracle.D[k, j]) == pytest.approx(ref.get(other, math.inf), abs=1e-4)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 1000))
def test_bounded_oracle_is_exact_near_and_an_upper_bound_far(seed):
    area = mtusp.random_area((9, 9), 0.15, seed=seed)
    cand, oracle = _setup(area, 2.0)
    idx = np.arange(len(cand.cells))
    block = oracle.block(idx, idx)
    for k, cell in enumerate(map(tuple, cand.cells)):
        ref = _dijkstra(area.free, cell)
        for j, other in enumerate(map(tuple, cand.cells)):
            exact = ref.get(other, math.inf)
            if exact <= 2.0:
                assert float(block[k, j]) == pytest.approx(exact, abs=1e-4)
            elif math.isfinite(exact):
                assert float(block[k, j]) >= exact - 1e-4


def test_grid_path_is_a_shortest_path():
    area = mtusp.random_area((10, 10), 0.25, seed=2)
    g = build_graph(area.free, 1.0)
    rr, cc = np.nonzero(area.free)
    a, b = (int(rr[0]), int(cc[0])), (int(rr[-1]), int(cc[-1]))
    ref = _dijkstra(area.free, a)
    if b not in ref:
        pytest.skip("the two corners are not connected on this map")
    cells = grid_path(g, int(g.index[a]), int(g.index[b]), ref[b])
    assert tuple(cells[0]) == a and tuple(cells[-1]) == b
    steps = np.abs(np.diff(cells, axis=0))
    assert (steps.max(axis=1) == 1).all()
    assert float(np.hypot(*np.diff(cells, axis=0).T).sum()) == pytest.approx(ref[b])


def _legal_moves(free: np.ndarray, cells: np.ndarray) -> bool:
    """Every step is a move the movement rule allows."""
    return all((r2, c2) in {m[:2] for m in legal_moves(free, r, c)} for (r, c), (r2, c2) in zip(cells[:-1], cells[1:]))


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 1000), density=st.floats(0.0, 0.4), short=st.booleans())
def test_grid_paths_are_shortest_legal_paths_even_with_a_short_hint(seed, density, short):
    """Between random pairs of cells: a path of legal moves as long as the textbook Dijkstra's; a length
    hint below the true length (``short``) is a bound the search drops; no path raises."""
    area = mtusp.random_area((12, 11), density, seed=seed)
    g = build_graph(area.free, 1.0)
    if g.n < 2:
        return
    rng = np.random.default_rng(seed)
    for _ in range(8):
        a, b = (int(k) for k in rng.choice(g.n, 2, replace=False))
        ca, cb = tuple(int(x) for x in g.cells[a]), tuple(int(x) for x in g.cells[b])
        ref = _dijkstra(area.free, ca)
        if cb not in ref:
            with pytest.raises(ValueError, match="different components"):
                grid_path(g, a, b, math.inf)
            continue
        cells = grid_path(g, a, b, ref[cb] * (0.5 if short else 1.0))
        assert tuple(cells[0]) == ca and tuple(cells[-1]) == cb and _legal_moves(area.free, cells)
        assert float(np.hypot(*np.diff(cells, axis=0).T).sum()) == pytest.approx(ref[cb], abs=1e-9)


@pytest.mark.parametrize("limit", [3.0, 7.5, math.inf])
def test_compiled_rows_equal_scipys_dijkstra(limit):
    """``_rows`` (the compiled search, split over threads for many sources) gives scipy's distances,
    bit for bit, bounded (inf beyond the limit) and unbounded, to any columns in any order."""
    from scipy.sparse.csgraph import dijkstra

    from mtusp.distances import _rows

    area = mtusp.random_area((30, 40), 0.3, seed=7)
    g = build_graph(area.free, 0.5)
    rng = np.random.default_rng(1)
    sources = rng.choice(g.n, 37, replace=False)
    columns = rng.choice(g.n, 50, replace=False)
    want = dijkstra(g.csr, directed=True, indices=sources, limit=limit)[:, columns].astype(np.float32)
    got = _rows(g, sources, columns, limit)
    if limit < math.inf:  # the bound cuts: some pairs are beyond it, some within
        assert np.isinf(want).any() and np.isfinite(want).sum() > len(sources)
    assert np.array_equal(got, want)
    assert np.array_equal(_rows(g, sources[:3], columns, limit), want[:3])  # one thread
    exact = dijkstra(g.csr, directed=True, indices=sources[:20], limit=limit)[:, columns]
    assert np.array_equal(_rows(g, sources[:20], columns, limit, np.float64), exact)
