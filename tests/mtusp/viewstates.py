"""Viewpoint-search problems and states for the tests: a bundled map set up, first routes (shuffled, so
that moves are left), and the check that a state is exactly that of its routes."""

import numpy as np

import mtusp
from mtusp.grid import reachable_mask
from mtusp.viewsearch import first_routes
from mtusp.viewstate import State
from mtusp.viewsetup import prepare_views, problem


def shuffled_state(seed, n=3, finish_at_start=False, alpha=1.0, R=6.0):
    area = mtusp.read_map(mtusp.bundled_map("random-32-32-10"))
    free = np.argwhere(area.free)
    cells = [tuple(int(v) for v in free[k]) for k in np.linspace(0, len(free) - 1, n).astype(int)]
    starts = [tuple(float(v) for v in area.cell_center(r, c)) for r, c in cells]
    reach = reachable_mask(area, cells)
    inst = prepare_views(area, reach, R, deadline=None)
    prob, _ = problem(inst, cells, starts, targets=reach, alpha=alpha, finish_at_start=finish_at_start)
    rng = np.random.default_rng(seed)
    st = first_routes(prob, rng)
    # shuffle the routes, so that there are moves to find
    st = State(prob, [list(rng.permutation(r)) for r in st.routes])
    return prob, st


def measured(prob, routes):
    return State(prob, routes).key()


def centre(area, r, c):
    """The map-frame centre of cell (r, c), as floats."""
    x, y = area.cell_center(r, c)
    return float(x), float(y)


def setup(name="random-32-32-10", R=6.0, n=2, finish_at_start=False, alpha=1.0):
    """A bundled map, n starts spread over its free cells, its view set-up and problem."""
    area = mtusp.read_map(mtusp.bundled_map(name))
    free = np.argwhere(area.free)
    cells = [tuple(int(v) for v in free[k]) for k in np.linspace(0, len(free) - 1, n).astype(int)]
    starts = [centre(area, r, c) for r, c in cells]
    reach = reachable_mask(area, cells)
    inst = prepare_views(area, reach, R, deadline=None)
    prob, oracle = problem(inst, cells, starts, targets=reach, alpha=alpha, finish_at_start=finish_at_start)
    return area, starts, inst, prob


def assert_consistent(st: State):
    """Lengths, chosen flags and the per-target count are exactly those of the routes; every target seen."""
    prob = st.prob
    fresh = State(prob, st.routes)
    assert np.allclose(st.lengths, fresh.lengths)
    assert (st.count == fresh.count).all()
    assert (st.chosen == fresh.chosen).all()
    assert (st.count > 0).all()
    points = [q for r in st.routes for q in r]
    assert len(points) == len(set(points))
