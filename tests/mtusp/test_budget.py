"""mtusp.budget: the plan's clock and what it keeps back; what a deadline cut, said in words."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from mtusp.budget import HUBS_MAX, HUBS_MIN, MIN_SETUP_S, Budget, cuts
from mtusp.errors import PlanInputError
from mtusp.vehicle import VehicleModel


def test_cuts_name_each_thing_a_deadline_took_and_nothing_else():
    assert cuts(complete_setup=True, candidates=900, iterations=12, merged=1) == ()
    got = cuts(complete_setup=False, candidates=300, iterations=0, merged=2)
    assert got == ("planned on cells 2 x 2 merged",
                   "the set-up stopped before the finest viewpoint levels (300 candidates kept)",
                   "no search: the first plan is the plan")


def test_the_budget_runs_from_its_start_and_keeps_its_reserve():
    now = time.monotonic()
    b = Budget.started(2.0, now - 0.5)
    assert b.t0 == now - 0.5 and b.deadline == b.t0 + 2.0 and b.end(0.5) == b.t0 + 1.5 and b.end(9.0) == b.t0
    assert Budget.started(None).end(0.5) is None and Budget.started(None).hubs() == HUBS_MAX
    assert Budget.started(1.0).hubs() == HUBS_MIN and Budget.started(5.0).hubs() == 25
    for bad in (now + 60.0, math.nan):
        with pytest.raises(PlanInputError, match="must be a time.monotonic"):
            Budget.started(2.0, bad)
    spent = Budget.started(1.0, now - 5.0)
    assert spent.setup_deadline(spent.end(0.2)) >= time.monotonic() + MIN_SETUP_S - 0.05  # the set-up's floor
    targets = np.ones((10, 10), dtype=bool)
    skid, car = VehicleModel(), VehicleModel(steering="car", turn_radius_m=1.0)
    assert Budget.reserve_s(targets, car, 2, 0.3) > Budget.reserve_s(targets, skid, 2, 0.3) > Budget.reserve_s(
        targets, skid, 2, None) > 0


def test_a_late_plan_is_said_with_what_its_deadline_cut():
    said = []
    Budget.started(1.0).say_if_late(("no search: the first plan is the plan",), said.append)
    assert said == []
    Budget.started(1.0, time.monotonic() - 2.0).say_if_late(("no search: the first plan is the plan",), said.append)
    assert len(said) == 1 and "over the 1 s asked" in said[0] and "(cut: no search" in said[0]
