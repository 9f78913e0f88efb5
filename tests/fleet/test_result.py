"""summarize(): a run's result from the record of what happened, nothing else."""

import numpy as np

import mtusp
from fleet.dropout import Loss
from fleet.result import RunRecord, summarize


def _rooms():
    free = np.ones((4, 9), dtype=bool)
    free[:, 4] = False  # two rooms, no door
    return mtusp.from_array(free, name="rooms")


def _record(area, seen, survivors, target=None, **kw):
    target = area.free.copy() if target is None else target
    values = dict(area=area, target=target, seen=seen, tracks={"a": np.array([[0.5, 0.5], [3.5, 0.5], [3.5, 3.5]])},
                  plans=(), replans=(), losses=(), ignored_signals=(), survivor_positions_m=survivors,
                  duration_s=2.5)
    values.update(kw)
    return RunRecord(**values)


def test_complete_counts_cells_and_driven_lengths():
    area = _rooms()
    r = summarize("complete", _record(area, area.free.copy(), {"a": (0.5, 0.5)}))
    assert r.ok and r.coverage == 1.0 and r.unseen_cells == 0 and r.target_cells == 32
    assert r.message == "every reachable free cell has been seen"
    assert r.driven_m == {"a": 6.0} and r.driven_makespan_m == 6.0 and r.duration_s == 2.5


def test_unseen_cells_no_survivor_can_reach_are_named():
    area = _rooms()
    seen = area.free.copy()
    seen[:, 5:] = False  # the east room (16 cells) unseen; the survivor stands in the west room
    lost = Loss(vehicle="b", cause="liveliness", detected_ns=1, detail="liveliness token gone")
    r = summarize("incomplete", _record(area, seen, {"a": (0.5, 0.5)}, losses=(lost,)))
    assert r.unseen_cells == 16 and r.coverage == 0.5
    assert r.message == ("the survivors finished their missions but 16 cells remain unseen; "
                         "16 of them cannot be reached by any surviving rover")
    assert r.losses == (lost,)
    # a survivor in the east room could reach them: nothing is said about reachability
    r = summarize("incomplete", _record(area, seen, {"a": (6.5, 0.5)}))
    assert r.message == "the survivors finished their missions but 16 cells remain unseen"


def test_no_survivor_and_unreachable_cells_and_a_failed_replan():
    area = _rooms()
    west = area.free.copy()
    west[:, 5:] = False
    seen = np.zeros_like(west)
    r = summarize("no_vehicle_left", _record(area, seen, {}, target=west))
    assert r.message == ("every vehicle was lost; 16 reachable free cells remain unseen; "
                         "16 free cells are unreachable from the rovers' starts")
    assert r.unreachable_cells == 16 and r.target_cells == 16
    r = summarize("replan_failed", _record(area, seen, {}, target=west, replan_error="ValueError: x"))
    assert r.message.startswith("replanning failed (ValueError: x); 16 reachable free cells unseen")


def test_the_result_keeps_its_own_copy_of_the_seen_mask():
    area = _rooms()
    seen = area.free.copy()
    r = summarize("complete", _record(area, seen, {}))
    seen[:] = False
    assert r.seen.sum() == 32
