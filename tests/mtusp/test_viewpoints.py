"""mtusp.viewpoints: the candidates' lattices, the view table (the checker's rule) and the greedy cover."""

import time

import numpy as np

import mtusp
from mtusp.grid import reachable_mask
from mtusp.viewpoints import build_views, greedy_cover, lattice_levels


def test_view_table_covers_every_target_and_matches_the_verifier():
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    reach = reachable_mask(area, [tuple(int(v) for v in np.argwhere(area.free)[0])])
    table = build_views(area, reach, 6.0, deadline=None)
    assert table.dense.any(axis=0).all()  # every target seen by some candidate
    for q in (0, table.n // 2, table.n - 1):
        x, y = area.cell_center(*table.cells[q])
        seen = mtusp.seen_mask(area, [(float(x), float(y))], 6.0, reach)
        assert set(table.view(q).tolist()) == set(table.target_id[seen].tolist())
        assert (table.dense[q] == np.isin(np.arange(len(table.target_cells)), table.view(q))).all()


def test_lattice_levels_are_coarse_first_and_interleave():
    targets = np.ones((40, 40), dtype=bool)
    levels = lattice_levels(targets, 2)
    # strides 8, 4, 2, each centred in its blocks (offsets 4, 2, 1): disjoint lattices, not nested
    assert [len(lv) for lv in levels] == [25, 100, 400]
    assert (levels[0] % 8 == 4).all() and (levels[1] % 4 == 2).all() and (levels[2] % 2 == 1).all()
    allc = np.concatenate(levels)
    assert len({tuple(c) for c in allc.tolist()}) == len(allc)


def test_a_cut_view_table_still_covers_everything():
    area = mtusp.read_map(mtusp.bundled_map("random-64-64-20"))
    reach = reachable_mask(area, [tuple(int(v) for v in np.argwhere(area.free)[0])])
    table = build_views(area, reach, 10.0, deadline=time.monotonic() - 1.0)  # past: only the coarsest level
    assert not table.complete
    assert table.dense.any(axis=0).all()
    picked = greedy_cover(table, np.zeros(len(table.target_cells), dtype=bool))
    assert table.dense[picked].any(axis=0).all()
