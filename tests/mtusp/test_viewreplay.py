"""A views plan made under a deadline is made again, identically, from its stats' replay record."""

from __future__ import annotations

import numpy as np
import pytest

import mtusp
from mtusp.errors import PlanInputError
from mtusp.viewreplay import ViewReplay


def _case():
    area = mtusp.read_map(mtusp.bundled_map("random-64-64-20"))
    free = np.argwhere(area.free)
    starts = [tuple(float(v) for v in area.cell_center(int(r), int(c))) for r, c in free[[0, len(free) // 2]]]
    return area, starts


@pytest.mark.parametrize("seconds", [0.6, 1.5])
def test_a_deadline_bound_plan_is_planned_again_identically_from_its_record(seconds):
    area, starts = _case()
    live = mtusp.plan(area, starts, 6.0, seed=1, time_limit_s=seconds).plan.to_json()
    rec = ViewReplay.from_stats(live["stats"])
    assert rec is not None and rec.hubs == live["stats"]["replay"]["hubs"]
    again = mtusp.plan(area, starts, 6.0, seed=1, time_limit_s=None, iterations=live["stats"]["iterations"],
                       replay=rec).plan.to_json()
    assert again["stats"]["candidates"] == live["stats"]["candidates"]
    assert again["stats"]["replay"] == live["stats"]["replay"]
    assert again["vehicles"] == live["vehicles"]


def test_the_recorded_bounds_bind_without_a_deadline():
    area, starts = _case()
    free = mtusp.plan(area, starts, 6.0, seed=1, time_limit_s=None, iterations=3).plan.to_json()
    assert free["stats"]["replay"]["view_limit"] is None and free["stats"]["replay"]["local_checks"] is None
    rec = ViewReplay(hubs=12, view_limit=300, local_checks=40)
    a = mtusp.plan(area, starts, 6.0, seed=1, time_limit_s=None, iterations=3, replay=rec).plan.to_json()
    b = mtusp.plan(area, starts, 6.0, seed=1, time_limit_s=None, iterations=3, replay=rec).plan.to_json()
    assert a["vehicles"] == b["vehicles"]
    assert a["stats"]["candidates"] < free["stats"]["candidates"]
    assert a["stats"]["replay"] == rec.to_json()


def test_a_bad_record_is_refused():
    with pytest.raises(PlanInputError, match="view_limit = -1"):
        ViewReplay(view_limit=-1)
    area, starts = _case()
    with pytest.raises(PlanInputError, match="needs method 'views'"):
        mtusp.plan(area, starts, 6.0, method="tabu", iterations=3, time_limit_s=None, replay=ViewReplay())
