"""The planner benchmark: corner starts, OR-Tools' distances (exact or upper bounds), its plans, the runner."""

from __future__ import annotations

import json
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
        assert r["ok"] and r["makespan_m"] > 0 and r["peak_rss_mib"] > 0
        assert r["wall_s"] < 1.5 + 2.0
