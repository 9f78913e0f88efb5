"""mtusp.errors: one tree, so that the CLI and the fleet catch every bad input as one ValueError."""

import numpy as np
import pytest

import mtusp
from mtusp.errors import MapError, MtuspError, PlanInputError


def test_the_tree():
    assert issubclass(MtuspError, ValueError)
    assert issubclass(MapError, MtuspError) and issubclass(PlanInputError, MtuspError)
    assert not issubclass(MapError, PlanInputError)


def test_the_planner_raises_its_own_types_naming_the_value():
    area = mtusp.from_array(np.ones((4, 4), dtype=bool))
    with pytest.raises(PlanInputError, match="-1"):
        mtusp.plan(area, [(0.5, 0.5)], -1.0, time_limit_s=None, iterations=1, seed=0)
    with pytest.raises(MapError):
        mtusp.read_map("no/such/map.pgm")
