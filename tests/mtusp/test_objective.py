"""The objective (eq. 1) and its comparison key."""

import math

import pytest
from hypothesis import given, settings, strategies as st

from mtusp.objective import objective, weigh


def test_by_hand():
    assert objective([3.0, 5.0], 1.0) == (5.0, 8.0)  # minimum time: the longest route, then the total
    assert objective([3.0, 5.0], 0.0) == (8.0, 8.0)  # minimum distance
    assert objective([3.0, 5.0], 0.25) == (0.25 * 5.0 + 0.75 * 8.0, 8.0)
    assert objective([], 1.0) == (0.0, 0.0)


def test_infinite_route_is_infinite_not_nan():
    for alpha in (0.0, 0.5, 1.0):
        f, _ = objective([1.0, math.inf], alpha)
        assert f == math.inf


@settings(deadline=None)
@given(st.lists(st.floats(0, 1e4), min_size=1, max_size=6), st.floats(0, 1))
def test_between_longest_and_total(costs, alpha):
    f, total = objective(costs, alpha)
    assert total == pytest.approx(sum(costs))
    assert max(costs) - 1e-6 <= f <= sum(costs) + 1e-6


def test_key_prefers_a_shorter_total_at_equal_makespan():
    assert objective([5.0, 2.0], 1.0) < objective([5.0, 3.0], 1.0)


@pytest.mark.parametrize("alpha", [0.0, 0.3, 1.0])
@pytest.mark.parametrize("costs", [[3.0, 5.0], [1.0, math.inf], [2.5]])
def test_the_search_key_and_the_kernels_weigh_as_the_objective(costs, alpha):
    """The viewpoint search's key and the compiled kernels' F are the objective's (alpha 0 with an
    infinite route: inf, not nan, everywhere)."""
    import numpy as np

    from mtusp import kernels
    from mtusp.viewstate import key_of

    want = objective(costs, alpha)
    worst, total = max(costs), sum(costs)            # eq. 1 worked out here, not by the code under test
    expected = worst if alpha == 1.0 else total if alpha == 0.0 else alpha * worst + (1 - alpha) * total
    assert want[0] == pytest.approx(expected) and want[1] == total
    assert key_of(np.array(costs), alpha) == want
    assert kernels._weigh(max(costs), sum(costs), alpha) == want[0]
    assert weigh(max(costs), sum(costs), alpha) == want[0]
