"""fleet.liverecords: the records every live viewer reads: a rover's progress through its waypoints,
the map's shape, the states as their page names, and that the records are frozen."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import fleet.liverecords as liverecords
from fleet.liverecords import UNSEEN, LiveDelta, LogLine, MapView, RoverState, RoverView


def _rover(reached: int, waypoints: int, **kw) -> RoverView:
    fields = dict(vehicle="ugv1", index=0, state=RoverState.DRIVING, x_m=1.0, y_m=2.0, heading_deg=90.0,
                  yaw_deg=0.0, mode="AUTO", armed=True, battery_pct=80.0, battery_v=12.1, reached=reached,
                  waypoints=waypoints, plan_version=1, radius_m=0.3, track=(), route=())
    return RoverView(**{**fields, **kw})


@pytest.mark.parametrize(("reached", "waypoints", "progress"), [
    (-1, 4, 0.0),      # none reached yet
    (0, 4, 0.25),      # the first of four
    (3, 4, 1.0),       # all
    (7, 4, 1.0),       # past the end (a stale index): never over 1
    (-1, 0, 0.0),      # no plan
    (5, 0, 0.0),
])
def test_progress_is_the_share_of_waypoints_reached(reached, waypoints, progress):
    assert _rover(reached, waypoints).progress == pytest.approx(progress)


def test_the_map_shape_is_the_grid_rows_by_columns():
    m = MapView(np.ones((3, 5), dtype=bool), 0.5, (1.0, -2.0))
    assert m.shape == (3, 5) and m.name == ""


def test_states_are_the_strings_the_page_shows():
    assert [s.value for s in RoverState] == ["waiting", "driving", "held", "stalled", "done", "lost"]
    assert RoverState("held") is RoverState.HELD and RoverState.LOST == "lost"
    with pytest.raises(ValueError):
        RoverState("parked")


def test_the_records_are_frozen_and_a_delta_is_no_reset_by_default():
    r = _rover(0, 2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.reached = 1   # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        LogLine(1, "event", "x").text = "y"   # type: ignore[misc]
    d = LiveDelta(seq=1, vehicles=("ugv1",), rovers=(r,), seen_cells=np.zeros((0, 2), int), tracks_added=(),
                  plan_version=None, plan_reason="", plan_changed=False, routes=(), coverage=None, log=(),
                  outcome=None)
    assert d.reset is False and dataclasses.replace(d, reset=True).reset is True


def test_unseen_is_no_rover_index_and_everything_exported_exists():
    assert UNSEEN == -1 and UNSEEN < 0   # rover indices are 0, 1, ...
    assert all(hasattr(liverecords, name) for name in liverecords.__all__)
