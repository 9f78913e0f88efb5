"""The planner warmed up before it is needed: its compiled kernels compiled, or loaded.

:func:`warm` compiles every kernel a plan calls (or loads it from numba's cache) with the argument
types the planner passes: ``python -c "from mtusp.warmup import warm; warm()"`` at install. The
planner's modules with kernels each register a warm-up (:func:`mtusp.jit.warmer`); importing the
planner (:mod:`mtusp.planner`, as this module does) imports every one of them, so the list of what
to warm is :mod:`mtusp.jit`'s own, kept by no hand (a module with kernels and no warm-up is
:func:`mtusp.jit.unwarmed`).

:func:`warm_up` loads the planner's compiled kernels (numba, from its cache, about 1.2 s of CPU in
a fresh process) by planning a tiny area, so that a process that will plan soon (a coordinator
waiting for its fleet) pays that fixed cost before its budget starts instead of inside it.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from mtusp import jit
from mtusp.area import Area
from mtusp.planner import plan
from mtusp.vehicle import rover_model

log = logging.getLogger(__name__)


def warm() -> None:
    """Compile (or load) every kernel with the argument types the planner passes."""
    jit.warm()


def warm_up() -> float:
    """Plan a tiny area once so that every kernel a plan calls is loaded; the seconds it took."""
    t = time.monotonic()
    free = np.ones((6, 6), dtype=bool)
    free[2:4, 2:4] = False
    plan(Area(free=free, resolution=1.0, name="warm-up"), [(0.5, 0.5), (5.5, 5.5)], 2.0, time_limit_s=None,
         iterations=2, seed=0, vehicle=rover_model())
    took = time.monotonic() - t
    log.info("planner warmed up in %.2f s (compiled kernels loaded)", took)
    return took
