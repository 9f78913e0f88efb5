"""A plan's time budget on a busy machine: what its deadline cut, and the fixed cost paid early.

:func:`cuts` names what a deadline took from a plan (the finer viewpoint levels of the set-up,
the search, planning on merged cells), for the log line of a plan that is late or cut short:
where the machine is too slow for the budget, the plan that is ready by the deadline is the
plan, and the log says so.

:func:`warm_up` loads the planner's compiled kernels (numba, from its cache, about 1.2 s of CPU
in a fresh process) by planning a tiny area: a process that will plan soon (a coordinator
waiting for its fleet) pays that fixed cost before its budget starts instead of inside it.
"""

from __future__ import annotations

import logging
import time

import numpy as np

log = logging.getLogger(__name__)


def cuts(*, complete_setup: bool, candidates: int, iterations: int, merged: int) -> tuple[str, ...]:
    """What a deadline cut: ``complete_setup`` False when the set-up stopped before the lattice's finest
    level (``candidates`` kept); ``iterations`` the search made; ``merged`` the factor by which cells
    were merged to fit the budget (1: none)."""
    out = []
    if merged > 1:
        out.append(f"planned on cells {merged} x {merged} merged")
    if not complete_setup:
        out.append(f"the set-up stopped before the finest viewpoint levels ({candidates} candidates kept)")
    if iterations == 0:
        out.append("no search: the first plan is the plan")
    return tuple(out)


def warm_up() -> float:
    """Plan a tiny area once so that every kernel a plan calls is loaded; the seconds it took."""
    from mtusp.area import Area
    from mtusp.planner import plan
    from mtusp.vehicle import rover_model

    t = time.monotonic()
    free = np.ones((6, 6), dtype=bool)
    free[2:4, 2:4] = False
    plan(Area(free=free, resolution=1.0, name="warm-up"), [(0.5, 0.5), (5.5, 5.5)], 2.0, time_limit_s=None,
         iterations=2, seed=0, vehicle=rover_model())
    took = time.monotonic() - t
    log.info("planner warmed up in %.2f s (compiled kernels loaded)", took)
    return took
