"""The planner's last stage: the shaped routes timed and, with a separation, deconflicted, in the budget.

:func:`timed_and_separated` times every route (:mod:`mtusp.timing`) and, given a separation, bends
first legs off the other rovers' places (:mod:`mtusp.departures`) and deconflicts
(:mod:`mtusp.deconflict`); :func:`separation_reserve_s` is what the planner keeps back from its
search for that, :func:`separation_job` the stage's deadline.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

from mtusp.area import Area
from mtusp.deconflict import deconflict
from mtusp.departures import clear_departures
from mtusp.document import Plan
from mtusp.separation import SeparationReport, Window
from mtusp.timing import timed_plan

__all__ = ["Separation", "separation_reserve_s", "timed_and_separated", "separation_job"]

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class Separation:
    """What the deconfliction stage is asked for: the gap between bodies (None: only time the routes),
    its tolerance window, and when it must be done (a ``time.monotonic()`` value, or None)."""

    separation_m: float | None
    window: Window = Window()
    deadline: float | None = None


SEPARATION_S_PER_M = 4e-5   # deconfliction seconds per metre of route and vehicle (docs/separation.md)
SEPARATION_SHARE_MAX = 0.3  # of the budget, at most
DECONFLICT_MIN_S = 0.5      # the deconfliction's least time, past the budget if need be


def separation_reserve_s(separation_m: float | None, n_vehicles: int, total_m: float | None = None,
                         time_limit_s: float | None = None) -> float:
    """Seconds the planner keeps back from its search for the deconfliction: grows with the routes' total
    length (once a first plan gives it) and the fleet, at most 30 % of the budget (measured: docs/separation.md)."""
    if separation_m is None:
        return 0.0
    guess = 0.05 + 0.01 * n_vehicles if total_m is None else 0.05 + SEPARATION_S_PER_M * total_m * n_vehicles
    return guess if time_limit_s is None else min(guess, SEPARATION_SHARE_MAX * time_limit_s)


def timed_and_separated(plan: Plan, job: Separation, area: Area) -> tuple[Plan, SeparationReport | None, dict]:
    """The plan's routes timed and (with a separation) deconflicted, first legs bent off the other rovers'
    places (:mod:`mtusp.departures`); its check; the stats to add (the makespan without: the plan as shaped)."""
    if job.separation_m is None:
        return timed_plan(plan), None, {}
    bent = dataclasses.replace(plan, vehicles=clear_departures(area, plan.vehicles, plan.vehicle, job.separation_m))
    dec = deconflict(bent, job.separation_m, window=job.window, deadline=job.deadline,
                     baseline_s=timed_plan(plan).makespan_s)
    log.info("deconfliction: %s in %.2f s (%d orders)", dec.report.summary(), dec.elapsed_s, dec.orders_tried)
    return dec.plan, dec.report, {"deconfliction": dec.stats_json()}


def separation_job(sep: Separation, t0: float, time_limit_s: float | None, n_vehicles: int,
                    total_m: float) -> Separation:
    """The deconfliction's deadline: the budget's end less the checks' share, but at least the time it is
    estimated to need (from the routes' length) from now: a plan a little over its budget beats one that
    fails its separation check for want of time (the overrun is said, as the set-up's is)."""
    if time_limit_s is None:
        return sep
    end = t0 + time_limit_s - 0.05 * time_limit_s   # the checks after it take little
    need = max(separation_reserve_s(sep.separation_m, n_vehicles, total_m), DECONFLICT_MIN_S)
    return dataclasses.replace(sep, deadline=max(end, time.monotonic() + need))
