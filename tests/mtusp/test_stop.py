"""Stopping criteria."""

import time

from mtusp.stop import AnyOf, Deadline, MaxIterations


def test_max_iterations():
    stop = MaxIterations(3)
    assert [stop(i) for i in range(5)] == [False, False, False, True, True]
    assert MaxIterations(0)(0)


def test_deadline():
    assert Deadline(time.monotonic() - 1.0)(0)
    assert not Deadline(time.monotonic() + 3600.0)(10**9)


def test_any_of():
    far = Deadline(time.monotonic() + 3600.0)
    assert AnyOf([far, MaxIterations(2)])(2)
    assert not AnyOf([far, MaxIterations(2)])(1)
    assert not AnyOf([])(10**9)  # no criterion: never stops (plan() refuses that case)
