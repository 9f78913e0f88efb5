"""Taut polylines: every segment free, the start and the surveillance points kept."""

import numpy as np
from hypothesis import given, settings, strategies as st

import mtusp
from mtusp.planner import prepare
from mtusp.taut import build_polyline, pull_taut


def test_l_corridor_by_hand():
    """An L-shaped corridor: the grid path round the corner becomes two straight legs."""
    free = np.zeros((5, 5), dtype=bool)
    free[0, :] = True  # top row
    free[:, 4] = True  # right column
    area = mtusp.from_array(free)
    cells = np.array([(0, c) for c in range(5)] + [(r, 4) for r in range(1, 5)])
    start = tuple(map(float, area.cell_center(0, 0)))
    wps = pull_taut(area, start, cells)
    assert wps == [tuple(map(float, area.cell_center(0, 4))), tuple(map(float, area.cell_center(4, 4)))]


def test_open_room_is_one_segment():
    free = np.ones((4, 6), dtype=bool)
    area = mtusp.from_array(free)
    cells = np.array([(3, 0), (2, 1), (2, 2), (1, 3), (1, 4), (0, 5)])
    wps = pull_taut(area, tuple(map(float, area.cell_center(3, 0))), cells)
    assert wps == [tuple(map(float, area.cell_center(0, 5)))]


def test_room_with_pillar_from_file(data_dir):
    area = mtusp.read_map(str(data_dir / "room-with-pillar.map"))
    start = tuple(map(float, area.cell_center(5, 0)))
    inst = prepare(area, [start], 2.0)
    nodes = [int(p) for p in inst.cand.set_nodes[len(inst.cover) // 2][:1]] + [int(inst.cand.set_nodes[-1][0])]
    wps, marks = build_polyline(area, inst.oracle, start, inst.start_nodes[0], nodes, None)
    _check(area, inst, start, nodes, wps, marks, None)


def _check(area, inst, start, nodes, wps, marks, finish):
    assert tuple(wps[0]) == start
    for p, q in zip(wps, wps[1:]):
        assert mtusp.segment_free(area, tuple(p), tuple(q))
        assert tuple(p) != tuple(q)  # no repeated points
    xs, ys = area.cell_center(inst.cand.cells[:, 0], inst.cand.cells[:, 1])
    expect = [(float(xs[n]), float(ys[n])) for n in nodes]
    got = [tuple(wps[i]) for i in marks]
    # each route node is a waypoint, marked as a surveillance point (repeated nodes share one mark)
    assert set(got) == set(expect)
    assert list(marks) == sorted(set(marks))
    if finish is not None:
        assert tuple(wps[-1]) == finish


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 1000), k=st.integers(1, 5), back=st.booleans())
def test_segments_free_and_points_kept(seed, k, back):
    area = mtusp.random_area((14, 14), 0.25, seed=seed)
    rr, cc = np.nonzero(area.free)
    start = tuple(map(float, area.cell_center(rr[0], cc[0])))
    inst = prepare(area, [start], 3.0)
    rng = np.random.default_rng(seed)
    nodes = [int(rng.choice(s)) for s in (inst.cand.set_nodes[int(j)]
                                          for j in rng.choice(len(inst.cover), size=min(k, len(inst.cover)),
                                                              replace=False))]
    finish = (start, inst.start_nodes[0]) if back else None
    wps, marks = build_polyline(area, inst.oracle, start, inst.start_nodes[0], nodes, finish)
    _check(area, inst, start, nodes, wps, marks, start if back else None)
    assert len(marks) <= len(nodes)


def test_the_leg_cache_gives_the_polylines_a_fresh_build_gives():
    """A plan made again on a reused set-up (its legs cache filled by the first) has the same
    waypoints, to the bit, as the first: cached legs are the legs a fresh build makes."""
    import mtusp

    area = mtusp.random_area((40, 40), 0.2, seed=3)
    free = np.argwhere(area.free)
    starts = [tuple(float(v) for v in area.cell_center(*free[i])) for i in (0, len(free) // 2, -1)]
    first = mtusp.plan(area, starts, 6.0, time_limit_s=None, iterations=30, seed=2)
    assert first.reuse is not None and len(first.reuse.legs) > 0
    again = mtusp.plan(area, starts, 6.0, time_limit_s=None, iterations=30, seed=2, reuse=first.reuse)
    for a, b in zip(first.plan.vehicles, again.plan.vehicles):
        assert np.array_equal(np.asarray(a.waypoints), np.asarray(b.waypoints))
        assert a.surveillance == b.surveillance
