"""The separation check: its verdict against brute-force sampling in wall-clock time, and its report."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mtusp.document import Plan, VehiclePlan
from mtusp.separation import REACH_M, SAMPLE_M, Track, check_separation, close_pairs
from mtusp.timing import timed_plan
from mtusp.vehicle import VehicleModel
from tests.mtusp.brute_separation import brute_force_gaps

RADIUS = 0.3
SEP = 0.3


_xy = st.tuples(st.integers(0, 12), st.integers(0, 12)).map(lambda p: (p[0] / 2, p[1] / 2))


@st.composite
def _instance(draw) -> Plan:
    vehicles, holds = [], {}
    for k in range(draw(st.integers(2, 3))):
        pts = draw(st.lists(_xy, min_size=1, max_size=4, unique=True))
        vid = f"v{k}"
        vehicles.append(VehiclePlan(id=vid, waypoints=np.array(pts, dtype=float)))
        holds[vid] = draw(st.lists(st.integers(0, 3), min_size=len(pts), max_size=len(pts)))
    plan = Plan(vehicles=tuple(vehicles), sensor_range_m=5.0, alpha=1.0,
                vehicle=VehicleModel(robot_radius_m=RADIUS, speed_m_s=1.0))
    return timed_plan(plan, holds, separation_m=SEP)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_instance())
def test_the_verdict_matches_brute_force_sampling_of_the_wall_clock(plan):
    report = check_separation(plan)
    timed, window = brute_force_gaps(plan, 0.2)
    cap = SEP + REACH_M
    # the check knows a gap to SAMPLE_M (each 10 cm sample stands for the route within 5 cm of it); the
    # brute force samples every 0.04 s, so at 1 m/s each it misses a closest approach by up to 0.04 m
    known = SAMPLE_M + 0.04
    assert report.least_gap_m == pytest.approx(min(timed, cap), abs=known)
    assert report.least_gap_window_m == pytest.approx(min(window, cap), abs=known)
    if abs(window - SEP) > known:
        assert report.ok == (window >= SEP)


def test_a_pass_by_a_parked_rover_is_known_to_a_sample():
    """A case the property test found: v1 passes v0 as v0 parks at its end; the check's gap (as timed)
    is 8 cm below the wall clock's, within what a sample stands for."""
    plan = Plan(vehicles=(VehiclePlan(id="v0", waypoints=np.array([[5.5, 3.5], [0.5, 1.0]])),
                          VehiclePlan(id="v1", waypoints=np.array([[0.0, 5.5], [0.5, 0.0]]))),
                sensor_range_m=5.0, alpha=1.0, vehicle=VehicleModel(robot_radius_m=RADIUS, speed_m_s=1.0))
    plan = timed_plan(plan, {"v0": [2, 0], "v1": [3, 0]}, separation_m=SEP)
    report = check_separation(plan)
    timed, _ = brute_force_gaps(plan, 0.2)
    assert timed < 0 and not report.ok
    assert timed - SAMPLE_M - 0.04 <= report.least_gap_m <= timed


def _pair(a_wps, b_wps, holds=None) -> Plan:
    plan = Plan(vehicles=(VehiclePlan(id="a", waypoints=np.array(a_wps, float)),
                          VehiclePlan(id="b", waypoints=np.array(b_wps, float))),
                sensor_range_m=5.0, alpha=1.0, vehicle=VehicleModel(robot_radius_m=RADIUS))
    return timed_plan(plan, holds, separation_m=SEP)


def test_two_routes_crossing_at_the_same_time_fail_by_name_and_place():
    report = check_separation(_pair([[0, 5], [10, 5]], [[5, 0], [5, 10]]))
    assert not report.ok
    (c,) = report.conflicts
    assert {c.a, c.b} == {"a", "b"} and c.gap_m < 0
    assert (c.x, c.y) == pytest.approx((5.0, 5.0), abs=0.5)
    assert report.summary().startswith("SEPARATION 0.3 m NOT KEPT within +-20 % (at most 20 s): 1 pairs, worst a and b")


def test_rovers_parked_one_metre_apart_keep_a_gap_of_0_4_m():
    report = check_separation(_pair([[0, 0]], [[1, 0]]))
    assert report.ok
    assert report.least_gap_m == pytest.approx(0.4) and report.least_gap_window_m == pytest.approx(0.4)
    assert report.to_json()["conflicts"] == []


def test_a_crossing_well_apart_in_time_is_fine_as_timed_but_not_within_the_window():
    # b reaches the crossing about 2.5 s after a left it: clear as timed, not if a runs 20 % slow and b fast
    report = check_separation(_pair([[0, 5], [10, 5]], [[5, 0], [5, 10]], {"b": [3, 0]}))
    assert report.least_gap_m > SEP
    assert not report.ok and report.least_gap_window_m < SEP


def test_close_pairs_are_all_pairs_within_reach():
    rng = np.random.default_rng(3)
    a = Track.of(rng.uniform(0, 5, (5, 2)))
    b = Track.of(rng.uniform(0, 5, (4, 2)))
    pairs = close_pairs(a, b, 0.9)
    d = np.hypot(a.xy[:, None, 0] - b.xy[None, :, 0], a.xy[:, None, 1] - b.xy[None, :, 1])
    expect = set(zip(*np.nonzero(d < 0.9)))
    assert set(zip(pairs.ia.tolist(), pairs.ib.tolist())) == expect and len(pairs.ia) == len(expect)
