"""The default method's search: the repair, the large-neighbourhood search, the set-up reuse, the time bound."""

import logging
import math
import time

import numpy as np
import pytest

import mtusp
from mtusp.errors import PlanInputError
from mtusp.stop import MaxIterations
from mtusp.viewsearch import SearchConfig, first_routes, repair, search
from mtusp.viewsetup import coarse_factor
from tests.mtusp.viewstates import assert_consistent, centre, setup


def test_repair_after_a_removal_restores_coverage():
    _, _, _, prob = setup()
    rng = np.random.default_rng(2)
    st = first_routes(prob, rng)
    gone = st.routes[0][:3]
    for q in gone:
        st.remove(q)
    st.set_route(0, st.routes[0][3:])
    assert (st.count == 0).any()
    repair(st, rng, noise=0.3)
    assert_consistent(st)


def test_search_never_returns_worse_than_its_start_and_is_reproducible():
    _, _, _, prob = setup(n=2)
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(7)
        st = first_routes(prob, rng)
        first = st.key()
        res = search(prob, st, rng=rng, stop=MaxIterations(30), config=SearchConfig())
        assert res.objective <= first[0] + 1e-9
        runs.append(res.routes)
    assert runs[0] == runs[1]


def test_plan_reuses_a_set_up_and_refuses_a_misfit():
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    starts = [centre(area, 31, 0), centre(area, 0, 31)]
    first = mtusp.plan(area, starts, 6.0, iterations=20, time_limit_s=None, seed=1)
    assert first.reuse is not None
    seen = mtusp.seen_mask(area, first.plan.vehicles[0].waypoints, 6.0)
    unseen = area.free & ~seen
    survivor = first.plan.vehicles[1]
    msgs = []
    again = mtusp.plan(area, [tuple(survivor.waypoints[1])], 6.0, unseen=unseen, warm_start=first.plan,
                       vehicle_ids=["ugv2"], iterations=20, time_limit_s=None, seed=1, reuse=first.reuse,
                       on_progress=msgs.append)
    assert again.report.ok, again.report.summary()
    assert again.reuse is first.reuse  # nothing set up again
    assert not any("candidate viewpoints" in m for m in msgs)
    assert (mtusp.seen_mask(area, again.plan.vehicles[0].waypoints, 6.0) | seen)[area.free].all()
    # another sensor range does not fit: set up afresh, still valid
    other = mtusp.plan(area, starts, 4.0, iterations=5, time_limit_s=None, seed=1, reuse=first.reuse)
    assert other.report.ok and other.reuse is not first.reuse


def test_the_time_limit_bounds_the_whole_call():
    area = mtusp.read_map(mtusp.bundled_map("random-64-64-20"))
    r, c = np.argwhere(area.free)[-1]
    starts = [centre(area, r, c)] * 3
    t = time.monotonic()
    res = mtusp.plan(area, starts, 10.0, time_limit_s=2.0, seed=1)
    wall = time.monotonic() - t
    assert res.report.ok
    assert wall < 2.0 * 1.5  # generous: a loaded machine; the planner itself aims below 2.0


def test_infinite_time_limit_is_refused():
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    with pytest.raises(PlanInputError, match="must be finite"):
        mtusp.plan(area, [centre(area, 31, 0)], 6.0, time_limit_s=math.inf)


def test_a_map_too_large_for_the_budget_is_planned_on_coarser_cells():
    assert coarse_factor(10_000, 1.0) == 1
    assert coarse_factor(1_000_000, 1.0) > 1
    assert coarse_factor(1_000_000, None) == 1
    free = np.ones((400, 400), dtype=bool)
    free[100:300, 195:205] = False
    area = mtusp.from_array(free, resolution=0.05)
    msgs = []
    res = mtusp.plan(area, [(0.5, 0.5), (1.0, 0.5)], 2.0, time_limit_s=1.0, seed=1, on_progress=msgs.append)
    assert res.report.ok, res.report.summary()
    assert res.area.resolution > area.resolution
    assert any("coarser" in m or "planning on" in m for m in msgs)
    # a replan on the map as given reuses the coarse set-up, with the unseen mask of the fine cells
    unseen = area.free.copy()
    unseen[:, :200] = False
    msgs.clear()
    again = mtusp.plan(area, [(12.0, 0.5)], 2.0, time_limit_s=1.0, seed=1, unseen=unseen, reuse=res.reuse,
                       on_progress=msgs.append)
    assert again.reuse is res.reuse and again.report.ok, again.report.summary()
    assert not any("candidate viewpoints" in m for m in msgs)
    assert 0 < again.report.target_cells < res.report.target_cells


def test_a_replan_with_reuse_leaves_out_what_the_survivors_cannot_reach():
    free = np.ones((10, 20), dtype=bool)
    free[:, 10] = False  # two rooms, no door
    area = mtusp.from_array(free)
    a, b = centre(area, 5, 2), centre(area, 5, 17)
    first = mtusp.plan(area, [a, b], 3.0, iterations=10, time_limit_s=None, seed=1)
    assert first.report.ok
    again = mtusp.plan(area, [a], 3.0, iterations=10, time_limit_s=None, seed=1, reuse=first.reuse,
                       vehicle_ids=["ugv1"])  # ugv2, alone in the right room, was lost
    assert again.reuse is first.reuse
    assert again.report.ok, again.report.summary()
    assert again.report.unreachable_cells == 10 * 9 and again.report.target_cells == 10 * 10


def test_others_max_is_the_longest_route_besides_a_and_b():
    """``_others_max`` against its definition, ties included (equal lengths are common: empty routes)."""
    from mtusp.kernels import _others_max

    rng = np.random.default_rng(5)
    for _ in range(300):
        n = int(rng.integers(1, 9))
        lengths = rng.integers(0, 4, size=n).astype(float) * 10.0
        a = int(rng.integers(n))
        got = _others_max(lengths, a)
        want = [max([lengths[k] for k in range(n) if k not in (a, b)], default=0.0) for b in range(n)]
        assert got.tolist() == want, (lengths, a)


def test_a_budget_below_the_floor_is_overrun_and_said_so():
    """``--seconds`` smaller than what the set-up, first plan and checks need: a valid plan, later than asked,
    and a progress message that says so (within the budget: no such message)."""
    area = mtusp.read_map(mtusp.bundled_map("random-64-64-20"))
    starts = [(1.5, 0.5), (1.5, 1.5)]
    msgs = []
    res = mtusp.plan(area, starts, 10.0, time_limit_s=0.01, seed=1, on_progress=msgs.append)
    assert res.report.ok, res.report.summary()
    assert any("over the 0.01 s asked" in m for m in msgs), msgs
    msgs.clear()
    # 8 s: the set-up's share, the search's deadline and the reserve after it scale with a loaded
    # machine's slowness; what does not (a time slice lost at the end) 5 % of 8 s absorbs
    mtusp.plan(area, starts, 10.0, time_limit_s=8.0, seed=1, on_progress=msgs.append)
    assert not any("over the" in m for m in msgs), msgs


def test_the_budget_counts_from_started():
    """``started`` in the past (a command's process start): the plan's clock and deadline count from it,
    so the call returns sooner by that much; a start in the future or not a time is refused."""
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    starts = [(1.5, 0.5), (1.5, 1.5)]
    t = time.monotonic()
    res = mtusp.plan(area, starts, 8.0, time_limit_s=2.0, seed=1, started=t - 1.2)
    took = time.monotonic() - t
    assert res.report.ok
    assert res.plan.stats.elapsed_s >= 1.2  # the plan's own clock began 1.2 s before the call
    assert took < 1.6, took  # ignoring ``started`` would search until about 2 s after the call
    for bad in (time.monotonic() + 60.0, float("nan")):
        with pytest.raises(mtusp.PlanInputError, match="started"):
            mtusp.plan(area, starts, 8.0, time_limit_s=2.0, started=bad)


def test_time_spent_before_the_call_does_not_cut_the_set_up_short():
    """The view set-up gets its share of what is left when it begins: a 10 s budget of which 5 s were
    spent before the call (a command's start) still sets up every lattice candidate of a small map,
    as a plan without a deadline does. Sharing the budget from ``started`` (40 % of 10 s, gone
    before the call) would leave the set-up only MIN_SETUP_S, less than this map's lattice takes
    even on an idle machine; 40 % of the 5 s left is several times what it takes on a loaded one."""
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    starts = [(1.5, 0.5), (1.5, 1.5)]
    whole = mtusp.plan(area, starts, 8.0, time_limit_s=None, iterations=1, seed=1).plan.stats
    late = mtusp.plan(area, starts, 8.0, time_limit_s=10.0, seed=1, started=time.monotonic() - 5.0).plan.stats
    assert whole.extra["replay"]["view_limit"] is None
    assert late.candidates == whole.candidates and late.extra["replay"]["view_limit"] is None, late


def test_a_budget_spent_before_the_call_still_gets_a_set_up_and_a_valid_plan(caplog):
    """All of the budget gone before the call: the set-up still gets MIN_SETUP_S (more than the two
    coarse levels, 15 + 57 candidates on this map, whose plans are far longer), the plan is valid,
    and the overrun warning says how much went before planning began."""
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    starts = [(1.5, 0.5), (1.5, 1.5)]
    with caplog.at_level(logging.WARNING, logger="mtusp.planner"):
        res = mtusp.plan(area, starts, 8.0, time_limit_s=2.0, seed=1, started=time.monotonic() - 3.0)
    assert res.report.ok
    assert res.plan.stats.candidates > 15 + 57, res.plan.stats
    assert "of a 2.00 s budget: 3.0" in caplog.text and "went before planning began" in caplog.text, caplog.text
