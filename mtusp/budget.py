"""A plan's time budget on a busy machine: the clock it runs on, what it keeps back, what its deadline cut.

:class:`Budget` is one plan's clock (wall and this thread's CPU time since the budget began) and the
deadlines drawn from it: the search ends when what is kept back for the stages after it
(:meth:`Budget.reserve_s`, :meth:`Budget.views_reserve_s`) is left. The constants below are those
shares, measured (docs/benchmarks.md). :func:`cuts` names what a deadline took from a plan (the finer
viewpoint levels of the set-up, the search, planning on merged cells), for the log line of a plan that
is late or cut short: where the machine is too slow for the budget, the plan that is ready by the
deadline is the plan, and the log says so.

The warm-up that pays the compiled kernels' loading before a budget starts is
:func:`mtusp.warmup.warm_up` (it plans, so it sits above the planner; this module sits below it).
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from mtusp.drivable import shaping_reserve_s
from mtusp.errors import PlanInputError
from mtusp.stop import AnyOf, Deadline, MaxIterations
from mtusp.timedstage import separation_reserve_s
from mtusp.vehicle import VehicleModel

log = logging.getLogger(__name__)

RESERVE_BASE_S = 0.2          # kept back from the search for the polylines and their check ...
RESERVE_S_PER_TARGET = 6e-5   # ... and this per target cell
MIN_SETUP_S = 0.1             # the least the view set-up gets, even when the budget is spent
SETUP_SHARE = 0.4             # of what is left when the view set-up begins
HUBS_MAX, HUBS_MIN, HUBS_PER_S = 48, 12, 5   # distance hubs of the view set-up (full rows cost time)
# once the first plan's stops are known (method views): 0.8 ms a stop, since the polylines, driven
# paths and check take 0.2-0.5 ms a waypoint of CPU, and a cluttered map's route has about two
# waypoints a stop (random-64-64-20: 0.16-0.22 s for 195)
VIEWS_RESERVE_BASE_S = 0.03
VIEWS_RESERVE_S_PER_STOP = 0.0008
VIEWS_RESERVE_S_PER_TARGET = 1e-6
SLOW_MAX = 6.0                # the most a busy machine's slowness scales the reserve by
LATE_SHARE, LATE_SLACK_S = 1.05, 0.05   # a plan later than this is said to be late
PROGRESS_EVERY_S = 2.0        # a progress message this often during the search


@dataclass(frozen=True)
class Budget:
    """One plan's clock: ``t0`` and ``cpu0`` the wall (``time.monotonic()``) and this thread's CPU clocks
    when the budget began, ``entered`` when planning began, ``time_limit_s`` the budget (None: none)."""

    time_limit_s: float | None
    t0: float
    cpu0: float
    entered: float = field(default_factory=time.monotonic)

    @staticmethod
    def started(time_limit_s: float | None, started: float | None = None) -> Budget:
        """The budget beginning now, or at ``started`` (a ``time.monotonic()`` reading from the past: a
        command's start, so that the budget bounds the whole command)."""
        t0, cpu0 = time.monotonic(), time.thread_time()  # this thread's: see views_reserve_s
        if started is not None:
            if not (math.isfinite(started) and started <= t0):
                raise PlanInputError(f"started = {started!r} must be a time.monotonic() reading from the past")
            # the CPU time since then is at most this process's: taken as busy all along unless it used
            # less CPU than that in all (a command's start on a busy machine: the slowness it shows counts)
            t0, cpu0 = started, max(cpu0 - (t0 - started), 0.0)
        return Budget(time_limit_s, t0, cpu0)

    @property
    def deadline(self) -> float | None:
        """The budget's end (None: no time limit)."""
        return None if self.time_limit_s is None else self.t0 + self.time_limit_s

    def end(self, reserve_s: float) -> float | None:
        """When the search must stop so that ``reserve_s`` is left (None: no time limit)."""
        return None if self.time_limit_s is None else self.t0 + max(self.time_limit_s - reserve_s, 0.0)

    def took_s(self) -> float:
        return time.monotonic() - self.t0

    def setup_deadline(self, end: float | None) -> float | None:
        """The view set-up's deadline: a share of what is left when it begins (time the caller spent
        before, a process's start and imports, is gone for it and for the search alike), and at least
        MIN_SETUP_S: with less the cover has only the coarse levels, whose plans are far longer (76 m
        instead of 46 m on a 969-cell hall) and for a car may not be drivable."""
        begun = time.monotonic()
        return None if end is None else begun + max(SETUP_SHARE * (end - begun), MIN_SETUP_S)

    def hubs(self) -> int:
        """The view set-up's distance hubs for this budget (full rows cost time)."""
        t = self.time_limit_s
        return HUBS_MAX if t is None else int(min(max(HUBS_PER_S * t, HUBS_MIN), HUBS_MAX))

    @staticmethod
    def reserve_s(targets: np.ndarray, model: VehicleModel, n: int, separation_m: float | None) -> float:
        """Seconds kept back from the search for the polylines, the shaping, the timing and the check."""
        base = RESERVE_BASE_S + RESERVE_S_PER_TARGET * float(targets.sum())
        return base + shaping_reserve_s(model, n) + separation_reserve_s(separation_m, n)

    def views_reserve_s(self, targets: np.ndarray, model: VehicleModel, n: int, separation_m: float | None,
                        stops: int, total_m: float) -> float:
        """The reserve once the first plan's ``stops`` and length are known, scaled on a busy machine by
        wall over this thread's CPU time so far (what follows is single-threaded computation; the
        process's CPU time would count the set-up's distance workers and make a loaded machine look idle)."""
        slow = min(max((time.monotonic() - self.t0) / max(time.thread_time() - self.cpu0, 1e-3), 1.0), SLOW_MAX)
        return slow * (VIEWS_RESERVE_BASE_S + VIEWS_RESERVE_S_PER_STOP * stops
                       + VIEWS_RESERVE_S_PER_TARGET * float(targets.sum()) + shaping_reserve_s(model, n, stops)
                       + separation_reserve_s(separation_m, n, total_m, self.time_limit_s))

    def is_late(self, took_s: float) -> bool:
        return self.time_limit_s is not None and took_s > LATE_SHARE * self.time_limit_s + LATE_SLACK_S

    def say_if_late(self, cut: tuple[str, ...], say: Callable[[str], None]) -> None:
        """Log what the deadline cut (a warning when the plan is late, else for the record), and say it
        when the plan is late."""
        if self.time_limit_s is None:
            return
        took = self.took_s()
        late = self.is_late(took)
        if cut:
            log.log(logging.WARNING if late else logging.INFO, "the %.2f s budget cut: %s", self.time_limit_s,
                    "; ".join(cut))
        if not late:
            return
        before = self.entered - self.t0  # spent before planning began (a command's start and imports)
        why = (f"{before:.2f} s of it went before planning began (the process's start and imports), and "
               if before >= 0.05 else "")
        log.warning("took %.2f s of a %.2f s budget: %sthe set-up, the first plan and the checks need the rest here",
                    took, self.time_limit_s, why)
        say(f"took {took:.1f} s, over the {self.time_limit_s:g} s asked: {why}on this map the set-up, the first "
            f"plan and the checks alone need the rest" + (f" (cut: {'; '.join(cut)})" if cut else ""))


def stop_at(iterations: int | None, deadline: float | None) -> AnyOf:
    """Stop after ``iterations`` (if given) or at the monotonic time ``deadline`` (if given)."""
    crit = []
    if iterations is not None:
        crit.append(MaxIterations(iterations))
    if deadline is not None:
        crit.append(Deadline(deadline))
    return AnyOf(crit)


class Progress:
    """The searches' ``on_best``: a debug log line each time, a progress message every two seconds."""

    def __init__(self, t0: float, say: Callable[[str], None]) -> None:
        self.t0, self.say, self.last = t0, say, time.monotonic()

    def __call__(self, it: int, value: float) -> None:
        log.debug("iteration %d: best objective %.2f", it, value)
        now = time.monotonic()
        if now - self.last > PROGRESS_EVERY_S:
            self.last = now
            self.say(f"{now - self.t0:.0f} s, iteration {it}: objective {value:.1f}")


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
