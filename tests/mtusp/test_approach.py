"""Where a point stands on the map, and the approach from a rover's position to its plan's start."""

import numpy as np
import pytest

from mtusp.approach import Placement, approach_path, describe_placement, placement
from mtusp.errors import PlanInputError
from mtusp.maps import from_array
from mtusp.visibility import segment_free


def _walled() -> "object":
    """20 x 20 cells of 1 m, a wall across y 9..10 from x 0 to 15 (row 0 is north)."""
    free = np.ones((20, 20), dtype=bool)
    free[10, :15] = False
    return from_array(free, 1.0)


def test_placement_tells_free_obstacle_and_outside():
    area = _walled()
    assert placement(area, 2.5, 2.5) is Placement.FREE
    assert placement(area, 5.5, 9.5) is Placement.OBSTACLE
    assert placement(area, -1100.0, 3.0) is Placement.OUTSIDE
    assert placement(area, float("nan"), 3.0) is Placement.OUTSIDE
    assert describe_placement(area, 2.5, 2.5) == ""
    assert "1100.0 m beyond its edge" in describe_placement(area, -1100.0, 3.0)
    assert "on an obstacle" in describe_placement(area, 5.5, 9.5)


def test_the_approach_goes_round_the_wall_and_ends_at_the_start():
    area = _walled()
    path = approach_path(area, (2.5, 17.5), (2.5, 2.5))
    assert tuple(path[0]) == (2.5, 17.5) and tuple(path[-1]) == (2.5, 2.5)
    assert all(segment_free(area, p, q) for p, q in zip(path, path[1:]))
    assert path[:, 0].max() >= 15.0  # round the end of the wall, not through it
    length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    assert length < 2 * (12.5 + np.hypot(12.5, 7.5))  # a shortest path, not a tour


@pytest.mark.parametrize("rover, message", [((-5.0, 3.0), "the rover is outside the map"),
                                            ((5.5, 9.5), "the rover is on an obstacle")])
def test_no_approach_from_outside_or_an_obstacle(rover, message):
    with pytest.raises(PlanInputError, match=message):
        approach_path(_walled(), rover, (2.5, 2.5))


def test_no_approach_to_a_start_cut_off_from_the_rover():
    free = np.ones((10, 10), dtype=bool)
    free[:, 5] = False
    with pytest.raises(PlanInputError, match="cannot be reached"):
        approach_path(from_array(free, 1.0), (1.5, 1.5), (8.5, 1.5))
