import numpy as np
import pytest

import mtusp
from fleet.seen import SeenTracker
from mtusp.grid import reachable_from_points


def _area(rows):
    return mtusp.from_array(np.array([[ch == "." for ch in r] for r in rows]), resolution=1.0)


def test_tracker_folds_positions_and_reports_coverage():
    area = _area(["....",
                  "....",
                  "@@@.",
                  "...."])
    target = reachable_from_points(area, [(0.5, 0.5)])
    t = SeenTracker(area, sensor_range_m=1.5, target=target)
    assert t.coverage == 0.0
    assert t.add("u", 0.5, 0.5)
    assert not t.add("u", 0.55, 0.5)  # closer than min_step: skipped
    new = t.update()
    assert new == int(t.seen.sum()) > 0
    seen_before = t.seen.copy()
    assert not t.seen[0, 0]           # behind the wall and out of range
    t.add("u", 2.5, 0.5)
    t.add("u", 3.5, 1.5)
    t.add("u", 3.5, 3.5)
    t.add("u", 0.5, 3.5)
    t.add("u", 1.5, 3.5)
    t.update()
    assert (t.seen >= seen_before).all()
    assert t.coverage == pytest.approx(1.0)
    assert not t.unseen().any()
    assert t.track_arrays()["u"].shape == (6, 2)


def test_points_seen_from_without_a_track():
    area = _area(["....", "....", "@@@.", "...."])
    t = SeenTracker(area, 1.5, area.free)
    t.add_seen_from(0.5, 0.5)
    assert t.update() > 0 and t.seen[3, 0]
    assert t.track_arrays() == {}


def test_tracker_ignores_positions_off_the_map_and_checks_inputs():
    area = _area(["..", ".."])
    t = SeenTracker(area, 1.0, area.free)
    t.add("u", 50.0, 50.0)
    assert t.update() == 0
    with pytest.raises(ValueError):
        SeenTracker(area, 0.0, area.free)
    with pytest.raises(ValueError, match="shape"):
        SeenTracker(area, 1.0, np.ones((3, 3), bool))
