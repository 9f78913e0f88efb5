"""mtusp.timedstage: the last stage times the routes, and with a separation deconflicts them, in budget."""

import time

import numpy as np
import pytest

import mtusp
from mtusp.document import Plan, VehiclePlan
from mtusp.timedstage import (DECONFLICT_MIN_S, SEPARATION_SHARE_MAX, Separation, separation_job,
                              separation_reserve_s, timed_and_separated)

FREE = np.ones((12, 12), dtype=bool)


def _crossing_plan():
    """Two rovers whose straight routes cross at the same moment, at the centre of an open map."""
    a = VehiclePlan(id="a", waypoints=np.array([[1.5, 6.0], [10.5, 6.0]]), surveillance=(1,))
    b = VehiclePlan(id="b", waypoints=np.array([[6.0, 1.5], [6.0, 10.5]]), surveillance=(1,))
    return Plan(vehicles=(a, b), sensor_range_m=4.0, alpha=1.0)


def test_without_a_separation_the_routes_are_only_timed():
    plan, report, stats = timed_and_separated(_crossing_plan(), Separation(separation_m=None), mtusp.from_array(FREE))
    assert report is None and stats == {}
    assert all(v.times_s is not None and v.times_s[0] == 0.0 for v in plan.vehicles)
    assert plan.vehicles[0].times_s[-1] == pytest.approx(9.0 / plan.vehicle.speed_m_s, rel=0.2)


def test_with_a_separation_the_crossing_is_deconflicted():
    plan, report, stats = timed_and_separated(_crossing_plan(), Separation(separation_m=0.5), mtusp.from_array(FREE))
    assert report is not None and report.ok, report.summary()
    assert "deconfliction" in stats
    assert [v.waypoints[0].tolist() for v in plan.vehicles] == [[1.5, 6.0], [6.0, 1.5]]


def test_the_reserve_grows_with_the_routes_and_is_capped_by_the_budget():
    assert separation_reserve_s(None, 3) == 0.0
    small, large = separation_reserve_s(0.3, 2, 100.0), separation_reserve_s(0.3, 2, 10_000.0)
    assert 0 < small < large
    assert separation_reserve_s(0.3, 2, 1e9, time_limit_s=10.0) == pytest.approx(SEPARATION_SHARE_MAX * 10.0)


def test_the_job_deadline_is_the_budget_end_but_never_less_than_its_need():
    sep = Separation(separation_m=0.3)
    assert separation_job(sep, 0.0, None, 2, 100.0) is sep
    t0 = time.monotonic()
    job = separation_job(sep, t0, 100.0, 2, 100.0)
    assert job.deadline == pytest.approx(t0 + 95.0)
    late = separation_job(sep, t0 - 100.0, 1.0, 2, 100.0)  # the budget is long spent
    assert late.deadline >= time.monotonic() + DECONFLICT_MIN_S - 0.1
