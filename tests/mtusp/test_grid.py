"""The grid graph: 8-connected moves without corner cutting, reachability, the variable-sized grid."""

import math

import numpy as np
import pytest

import mtusp
from mtusp.grid import (build_graph, components, largest_component, reachable_from_points, reachable_mask,
                        variable_grid)
from tests.mtusp.moves import legal_moves


def _edges(graph):
    coo = graph.csr.tocoo()
    return {(tuple(graph.cells[a]), tuple(graph.cells[b])): w for a, b, w in zip(coo.row, coo.col, coo.data)}


def test_moves_and_weights_by_hand():
    free = np.ones((2, 2), dtype=bool)
    e = _edges(build_graph(free, 0.5))
    assert e[((0, 0), (0, 1))] == pytest.approx(0.5)
    assert e[((0, 0), (1, 1))] == pytest.approx(0.5 * math.sqrt(2))
    assert e[((0, 1), (1, 0))] == pytest.approx(0.5 * math.sqrt(2))
    assert len(e) == 2 * 6  # 4 straight + 2 diagonal, both directions


def test_no_corner_cutting():
    free = np.array([[True, False],
                     [True, True]])
    e = _edges(build_graph(free, 1.0))
    assert ((0, 0), (1, 1)) not in e  # needs both (0, 1) and (1, 0) free
    squeeze = np.array([[True, False],
                        [False, True]])
    assert build_graph(squeeze, 1.0).csr.nnz == 0
    labels, count = components(squeeze)
    assert count == 2 and labels[0, 0] != labels[1, 1]


def test_reachability_by_hand():
    free = np.array([[True, True, False, True],
                     [False, True, False, True],
                     [True, False, False, True]])
    area = mtusp.from_array(free)
    m = reachable_mask(area, [(0, 0)])
    assert m.tolist() == [[True, True, False, False],
                          [False, True, False, False],
                          [False, False, False, False]]  # (2, 0) touches (1, 1) only by a corner
    both = reachable_mask(area, [(0, 0), (2, 3)])
    assert both[:, 3].all() and not both[2, 0]
    assert not reachable_mask(area, [(0, 2)]).any()  # a blocked start reaches nothing
    # the same from map-frame points (row 0 is the top row: y = 2.5)
    assert (reachable_from_points(area, [(0.5, 2.5)]) == m).all()


def test_reachable_cells_are_the_graph_component():
    area = mtusp.random_area((20, 20), 0.35, seed=3)
    rr, cc = np.nonzero(area.free)
    start = (int(rr[0]), int(cc[0]))
    from scipy.sparse.csgraph import breadth_first_order

    g = build_graph(area.free, 1.0)
    order = breadth_first_order(g.csr, int(g.index[start]), directed=False, return_predecessors=False)
    by_graph = np.zeros(area.shape, dtype=bool)
    by_graph[g.cells[order, 0], g.cells[order, 1]] = True
    assert (reachable_mask(area, [start]) == by_graph).all()


def test_largest_component():
    free = np.array([[True, False, True, True],
                     [False, False, True, True]])
    assert largest_component(free).tolist() == [[False, False, True, True], [False, False, True, True]]
    assert not largest_component(np.zeros((2, 2), dtype=bool)).any()


def test_variable_grid_blocks_are_uniform():
    area = mtusp.random_area((15, 17), 0.3, seed=8)
    vg = variable_grid(area.free)
    for r0, r1 in zip(vg.row_breaks[:-1], vg.row_breaks[1:]):
        assert (area.free[r0:r1] == area.free[r0]).all()
    for c0, c1 in zip(vg.col_breaks[:-1], vg.col_breaks[1:]):
        assert (area.free[:, c0:c1] == area.free[:, [c0]]).all()


@pytest.mark.parametrize("seed", range(6))
def test_components_number_as_scipy_labels_them(seed):
    """The compiled labelling gives ``scipy.ndimage.label``'s 4-connected labels, number for number."""
    from scipy import ndimage

    free = np.random.default_rng(seed).random((23, 31)) > 0.2 + 0.08 * seed
    labels, count = components(free)
    want, want_count = ndimage.label(free, structure=[[0, 1, 0], [1, 1, 1], [0, 1, 0]])
    assert count == want_count > 1 and (labels == want).all()
    assert components(np.zeros((3, 4), dtype=bool))[1] == 0


@pytest.mark.parametrize("seed", range(3))
def test_the_graph_rows_hold_every_legal_move_once_in_column_order(seed):
    """Each node's row lists exactly its legal moves (8 neighbours, free, a diagonal with both sides
    free), at cell size or its sqrt(2) multiple, by ascending column (the canonical CSR order)."""
    area = mtusp.random_area((17, 13), 0.3, seed=seed)
    free, res = area.free, 0.25
    g = build_graph(free, res)
    for k, (r, c) in enumerate(g.cells):
        want = {int(g.index[r2, c2]): res * length for r2, c2, length in legal_moves(free, r, c)}
        row = slice(g.indptr[k], g.indptr[k + 1])
        assert list(g.indices[row]) == sorted(want), (r, c)
        assert g.weights[row] == pytest.approx([want[j] for j in sorted(want)], rel=1e-12)
