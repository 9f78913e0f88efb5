"""The planner benchmark: corner starts, OR-Tools' distances (exact or upper bounds), its plans, the runner;
the peer suite: its instances, the stock peer (greedy viewpoint cover + OR-Tools routing), its runner."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import mtusp  # noqa: E402
from mtusp.distances import DistanceOracle  # noqa: E402
from mtusp.planner import prepare  # noqa: E402
from mtusp.taut import build_polyline  # noqa: E402
from tools.bench_planner import _max_candidates, corner_starts, main  # noqa: E402
from tools.ortools_model import model_distances  # noqa: E402


@pytest.fixture(scope="module")
def small():
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    starts = corner_starts(area, 3)
    return area, starts, prepare(area, starts, 6.0)


def test_corner_starts_are_the_distinct_free_cells_nearest_the_corner(small):
    area, starts, _ = small
    cells = [area.cell_of(x, y) for x, y in starts]
    assert len(set(cells)) == 3
    assert all(area.free[r, c] for r, c in cells)
    rr, cc = np.nonzero(area.free)
    x, y = area.cell_center(rr, cc)
    dist = np.hypot(x - area.origin[0], y - area.origin[1])
    worst = max(np.hypot(sx - area.origin[0], sy - area.origin[1]) for sx, sy in starts)
    chosen = set(cells)
    closer = [(r, c) for r, c, d in zip(rr, cc, dist) if d < worst - 1e-9]
    assert set(closer) <= chosen


def test_method_names():
    assert _max_candidates("ortools") is None
    assert _max_candidates("ortools-c3") == 3
    with pytest.raises(ValueError, match="ortools-c0"):
        _max_candidates("ortools-c0")


def test_model_distances_exact_where_known_and_upper_bounds_elsewhere(small):
    _, _, inst = small
    exact = inst.oracle.D.astype(np.float64)
    assert inst.oracle.complete and np.isfinite(exact).all()
    assert model_distances(inst.oracle).bounded_pairs == 0
    full = np.zeros(len(inst.cand.cells), dtype=bool)
    full[inst.start_nodes] = True
    local = DistanceOracle(inst.oracle.graph, inst.cand, 4.0, workers=1, full_rows=full, hubs=4)
    known = np.isfinite(local.D)
    assert not known.all()
    got = model_distances(local)
    assert got.bounded_pairs == int((~known).sum()) > 0 and got.hubs == 4
    assert np.allclose(got.metres[known], exact[known], atol=1e-3)
    assert (got.metres >= exact - 1e-3).all()
    assert (got.metres[~known] > exact[~known] + 1e-3).any()  # some bounds are loose, so the check means something
    fresh = DistanceOracle(inst.oracle.graph, inst.cand, 4.0, workers=1, full_rows=full, hubs=4)
    assert np.allclose(model_distances(fresh, exact=True).metres, exact, atol=1e-3)


def test_ortools_plan_visits_every_set_and_verifies(small):
    pytest.importorskip("ortools")
    import time

    from tools.ortools_model import solve

    area, starts, inst = small
    run = solve(inst, time.monotonic() + 2.0, max_candidates=1)
    assert run.routes is not None, run.status
    visited = {c for r in run.routes for c in r}
    assert {int(s[0]) for s in inst.cand.set_nodes} <= visited
    paths = {}
    for v, nodes in enumerate(run.routes):
        paths[f"ugv{v + 1}"], _ = build_polyline(area, inst.oracle, starts[v], inst.start_nodes[v], list(nodes), None)
    report = mtusp.verify(area, paths, 6.0, inst.targets, inst.unreachable_cells)
    assert report.ok, report.summary()
    makespan = max(float(np.hypot(*np.diff(w, axis=0).T).sum()) if len(w) > 1 else 0.0 for w in paths.values())
    assert makespan <= run.model_makespan_m + 0.05  # taut polylines are never longer than the grid paths


def test_runner_writes_json_for_ours_and_ortools(tmp_path):
    pytest.importorskip("ortools")
    out = tmp_path / "bench.json"
    assert main(["--instances", "lak307d", "--budgets", "1.5", "--methods", "tabu,ortools-c1", "--no-first",
                 "--out", str(out)]) == 0
    results = json.loads(out.read_text())["results"]
    assert [r["method"] for r in results] == ["tabu", "ortools-c1"]
    for r in results:
        assert "error" not in r, r
        assert r["ok"] and r["makespan_m"] > 0 and r["peak_rss_mib"] > 0 and r["wall_s"] > 0


# ---- the peer suite (issue 10) ----

from tools import instances, peer_stock  # noqa: E402


def _tiny():
    free = np.ones((14, 18), dtype=bool)
    free[3:11, 6:8] = False  # a wall with a way round at both ends
    free[6, 12:17] = False
    return mtusp.from_array(free, 1.0, name="tiny")


def test_instances_span_the_range_and_are_deterministic():
    assert len(instances.SPECS) >= 10
    loaded = [instances.load(n) for n in instances.SPECS]
    sizes = [i.area.height * i.area.width for i in loaded]
    assert min(sizes) == 32 * 32 and max(sizes) == 256 * 256
    assert {i.vehicles for i in loaded} >= {2, 8} and all(2 <= i.vehicles <= 8 for i in loaded)
    assert min(i.sensor_range_m for i in loaded) == 6 and max(i.sensor_range_m for i in loaded) == 25
    for name in ("random-32-s1", "office-48x64-s3", "blobs-128-s6"):
        a, b = instances.load(name), instances.load(name)
        assert np.array_equal(a.area.free, b.area.free) and a.starts == b.starts
    assert not np.array_equal(instances.office((48, 64), seed=3).free, instances.office((48, 64), seed=4).free)
    for inst in loaded:
        big = instances.largest_component(inst.area.free)
        cells = [inst.area.cell_of(x, y) for x, y in inst.starts]
        assert len(set(cells)) == inst.vehicles and all(big[r, c] for r, c in cells), inst.name
    with pytest.raises(ValueError, match="nowhere"):
        instances.load("nowhere")


def test_grid_graph_moves_diagonally_only_past_free_corners():
    _, _, open_graph = peer_stock.grid_graph(np.ones((2, 2), dtype=bool), 2.0)
    assert np.isclose(open_graph[0, 3], 2.0 * np.sqrt(2.0)) and np.isclose(open_graph[0, 1], 2.0)
    _, _, pinched = peer_stock.grid_graph(np.array([[True, False], [False, True]]), 1.0)
    assert pinched.nnz == 0
    _, _, half = peer_stock.grid_graph(np.array([[True, True], [False, True]]), 1.0)
    assert half[0, 2] == 0 and np.isclose(half[0, 1], 1.0) and np.isclose(half[1, 2], 1.0)


def test_greedy_cover_sees_every_target_and_picks_the_widest_view_first():
    import time

    area = _tiny()
    targets = peer_stock.reachable_targets(area, [(0.5, 0.5)])
    cover = peer_stock.greedy_cover(area, targets, 5.0, time.monotonic() + 30)
    assert cover.lattice_stride == 1 == peer_stock.lattice_stride(5.0, 1.0) and not cover.truncated
    assert cover.candidates == cover.candidates_viewed == int(targets.sum())
    assert cover.greedy + cover.singletons == len(cover.cells)
    xs, ys = area.cell_center(cover.cells[:, 0], cover.cells[:, 1])
    seen = mtusp.seen_mask(area, np.stack([xs, ys], axis=1), 5.0, targets)
    assert np.array_equal(seen, targets)
    first = mtusp.seen_mask(area, [(xs[0], ys[0])], 5.0, targets).sum()
    rr, cc = np.nonzero(targets)
    widest = max(mtusp.seen_mask(area, [p], 5.0, targets).sum() for p in zip(*area.cell_center(rr, cc)))
    assert first == widest
    assert peer_stock.lattice_stride(25.0, 1.0) == 6 and peer_stock.lattice_stride(3.0, 1.0) == 1
    late = peer_stock.greedy_cover(area, targets, 5.0, time.monotonic() - 1)  # no time: every target its own
    assert late.truncated and late.greedy == 0 and late.singletons == int(targets.sum())


def test_pull_taut_keeps_the_path_end_and_free_segments():
    area = _tiny()
    path = np.array([(r, 4) for r in range(1, 12)] + [(12, c) for c in range(5, 10)]
                    + [(r, 9) for r in range(11, 1, -1)])  # down past the wall's end, up the other side
    pts = peer_stock.pull_taut(area, area.cell_center(1, 4), path)
    assert pts[-1] == tuple(float(t) for t in area.cell_center(2, 9))
    assert 1 < len(pts) < len(path) - 1
    chain = [tuple(float(t) for t in area.cell_center(1, 4))] + pts
    assert all(mtusp.segment_free(area, a, b) for a, b in zip(chain, chain[1:]))


def test_peer_plan_verifies_and_keeps_its_viewpoints():
    pytest.importorskip("ortools")
    area = _tiny()
    starts = [(0.5, 0.5), (1.5, 0.5)]
    res = peer_stock.plan_peer(area, starts, 5.0, time_limit_s=1.0)
    assert res.solutions >= 1 and res.first_solution_s is not None
    paths = {f"ugv{k + 1}": p for k, p in enumerate(res.paths)}
    report = mtusp.verify(area, paths, 5.0, res.targets)
    assert report.ok, report.summary()
    assert all(tuple(p[0]) == s for p, s in zip(res.paths, starts))
    waypoints = {tuple(w) for p in res.paths for w in p}
    xs, ys = area.cell_center(res.cover.cells[:, 0], res.cover.cells[:, 1])
    assert {(float(x), float(y)) for x, y in zip(xs, ys)} <= waypoints
    assert 0 < res.makespan_m <= res.model_makespan_m + 1e-6  # taut legs are never longer than grid paths
    with pytest.raises(ValueError, match="time_limit_s"):
        peer_stock.plan_peer(area, starts, 5.0, time_limit_s=0)


def test_peer_suite_runner_writes_both_solvers_and_the_ratio(tmp_path, capsys):
    pytest.importorskip("ortools")
    out = tmp_path / "peer.json"
    assert main(["--suite", "peer", "--instances", "random-32-s1", "--budgets", "1", "--solvers", "peer,ours",
                 "--out", str(out)]) == 0
    results = json.loads(out.read_text())["results"]
    assert [r["solver"] for r in results] == ["peer", "ours"]
    for r in results:
        assert "error" not in r, r
        assert r["ok"] and r["makespan_m"] > 0 and r["peak_rss_mib"] > 0
        assert r["process_s"] >= r["wall_s"] > 0 and r["first_plan_s"] is not None
        assert r["target_cells"] == results[0]["target_cells"] > 0
    printed = capsys.readouterr().out
    ratio = results[1]["makespan_m"] / results[0]["makespan_m"]
    assert f"{ratio:.3f}" in printed and re.search(r"geometric mean of ours / .*peer at 1 s", printed)
