"""A viewpoint-search state to test moves on: first routes on a bundled map, shuffled so that moves are left."""

import numpy as np

import mtusp
from mtusp.grid import reachable_mask
from mtusp.viewsearch import State, first_routes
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
