"""The picture of a run (mtusp.app.figure.save_run_png): one panel per plan version, the tracks cut
where each replan began, the lost rover's track ending in its last panel; drawn with matplotlib into
a real PNG file, from a run record as the coordinator hands it over (fleet.result.summarize)."""

from __future__ import annotations

import matplotlib.image
import numpy as np

import mtusp
from fleet.dropout import Loss
from fleet.result import PlanRecord, ReplanRecord, RunRecord, summarize
from mtusp.app.figure import _label, _segments, save_run_png
from mtusp.document import Plan


def _plan(*routes: tuple[str, list]) -> Plan:
    return Plan.from_json({"vehicles": [{"id": vid, "waypoints": wps, "surveillance": [len(wps) - 1]}
                                        for vid, wps in routes], "sensor_range": 8.0, "alpha": 1.0})


def _result(replanned: bool):
    area = mtusp.read_map(mtusp.bundled_map("empty-32-32"))
    first = PlanRecord(version=1, reason="initial", time_ns=1, plan_seconds=0.5,
                       plan=_plan(("ugv1", [[1.5, 1.5], [10.5, 1.5], [10.5, 20.5]]),
                                  ("ugv2", [[30.5, 1.5], [30.5, 30.5]])))
    tracks = {"ugv1": np.array([[1.5, 1.5], [5.0, 1.5], [9.0, 1.5]]),
              "ugv2": np.array([[30.5, 1.5], [30.5, 8.0], [30.5, 15.0], [25.0, 20.0], [20.0, 25.0]])}
    plans, replans, losses = (first,), (), ()
    if replanned:
        plans += (PlanRecord(version=2, reason="dropout", time_ns=2, plan_seconds=0.3,
                             plan=_plan(("ugv2", [[30.5, 15.0], [20.0, 25.0], [10.5, 20.5]]))),)
        replans = (ReplanRecord(version=2, reason="dropout", lost=("ugv1",), survivors=("ugv2",), detected_ns=1,
                                started_ns=2, held_ns=3, plan_seconds=0.3, failed=(), unseen_cells=40,
                                track_index={"ugv1": 3, "ugv2": 3}),)
        losses = (Loss("ugv1", "heartbeat", 1),)
    else:
        tracks = {"ugv1": tracks["ugv1"]}
    seen = np.zeros(area.shape, dtype=bool)
    seen[:16] = True
    record = RunRecord(area=area, target=area.free.copy(), seen=seen, tracks=tracks, plans=plans, replans=replans,
                       losses=losses, ignored_signals=(), survivor_positions_m={"ugv2": (20.0, 25.0)},
                       duration_s=12.0)
    return area, summarize("incomplete", record)


def test_each_plan_version_is_a_panel_and_the_tracks_are_cut_where_its_replan_began():
    _, result = _result(replanned=True)
    (v1, start1, stop1), (v2, start2, stop2) = _segments(result)
    assert (v1.version, start1, stop1) == (1, {}, {"ugv1": 3, "ugv2": 3})
    assert (v2.version, start2, stop2) == (2, {"ugv1": 3, "ugv2": 3}, None)
    assert [_label(rec, result) for rec, _, _ in _segments(result)] == ["plan v1 (initial)", "plan v2 (lost ugv1)"]


def test_the_picture_is_a_png_one_panel_wide_per_plan_version(tmp_path):
    sizes = {}
    for replanned in (False, True):
        area, result = _result(replanned)
        path = save_run_png(tmp_path / f"run-{replanned}.png", area, result, title="a run")
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        height, width = matplotlib.image.imread(path).shape[:2]
        sizes[replanned] = (width, height)
    (w1, h1), (w2, h2) = sizes[False], sizes[True]
    assert w2 > 1.6 * w1 and 0.8 < h2 / h1 < 1.25, sizes        # a second panel beside the first
