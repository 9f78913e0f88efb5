"""mtusp.viewplan: the default method's stages: merged cells where a start allows, the replay's hard stop,
what the method records (no cover sets, the set-up for reuse, the replay record)."""

from __future__ import annotations

import time

import numpy as np

import mtusp
from mtusp.viewplan import _coarse_area, _HardStop, _warm_views
from mtusp.viewreplay import ViewReplay


def test_cells_are_merged_less_where_a_start_would_fall_in_a_blocked_merged_cell():
    free = np.ones((12, 12), dtype=bool)
    free[0:2, 2:4] = False  # in the 4 x 4 and 3 x 3 merged cells of the start at (0.5, 11.5), not the 2 x 2
    area = mtusp.from_array(free)
    said = []
    got = _coarse_area(area, [(0.5, 11.5)], 4, said.append)
    assert got.resolution == 2.0 and "planning on 2 m cells (6 x 6) instead of 1 m" in said[0]
    assert _coarse_area(area, [(0.5, 11.5)], 1, said.append) is area and len(said) == 1


def test_the_hard_stop_fires_at_the_end_or_at_the_replayed_check_and_says_which():
    replayed = _HardStop(None, 3)
    assert [replayed() for _ in range(4)] == [False, False, True, True] and replayed.fired == 3
    late = _HardStop(time.monotonic() - 1.0, None)
    assert late() and late.fired == 1
    assert not _HardStop(None, None)()


def test_the_method_records_no_sets_its_set_up_and_the_replay():
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    res = mtusp.plan(area, [(1.0, 1.0), (30.0, 30.0)], 6.0, iterations=5, time_limit_s=None, seed=1)
    st = res.plan.stats
    assert res.cover is None and res.cover_rects == () and st.sets == 0 and st.cover == "lattice"
    assert st.candidates == res.reuse.table.n and ViewReplay.from_stats(res.plan.to_json()["stats"]) == ViewReplay(
        coarsen=1, hubs=res.reuse.hubs, view_limit=None, local_checks=None)
    warm = _warm_views(res.plan, ["ugv2", "new"], res.reuse.table.cells, area)
    marks = res.plan.vehicles[1].surveillance
    assert warm[1] == [] and len(warm[0]) == len(marks)
