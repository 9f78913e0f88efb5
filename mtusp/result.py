"""What :func:`mtusp.plan` returns: the plan document with what it was planned on.

The plan document itself (:class:`~mtusp.document.Plan` and its parts) lives in
:mod:`mtusp.document`; the file format is described in docs/plan-format.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from mtusp.area import Area
from mtusp.cover import Cover, Rect
from mtusp.document import Objective, Plan, PlanStats, VehiclePlan, Verification
from mtusp.objective import objective
from mtusp.visibility import VerificationReport

if TYPE_CHECKING:  # the views method's set-up: the planner's heavy half, not loaded for a result's type
    from mtusp.viewsetup import ViewInstance

__all__ = ["Objective", "Plan", "PlanResult", "PlanStats", "VehiclePlan", "Verification"]


@dataclass(frozen=True)
class PlanResult:
    """The plan, its check, and what it was planned on.

    ``plan.verification`` is ``report`` as the document writes it (set from ``report``
    when the planner did not set it), so ``plan.to_json()`` is the whole plan file.
    ``cover``: the sets the methods tabu and paper planned on (None for the method views, which
    plans on viewpoints, not sets).
    """

    plan: Plan
    report: VerificationReport
    cover: Cover | None
    area: Area
    targets: np.ndarray = field(repr=False)
    stats: PlanStats
    reuse: ViewInstance | None = field(default=None, repr=False, compare=False)
    """What a replan may reuse (``plan(..., reuse=result.reuse)``): the default method's set-up."""

    def __post_init__(self) -> None:
        if self.plan.verification is None:
            object.__setattr__(self, "plan", dataclasses.replace(self.plan,
                                                                 verification=Verification.from_report(self.report)))

    @property
    def objective(self) -> float:
        """The plan's objective value F (eq. 1), from its path lengths and alpha (:func:`mtusp.objective.objective`)."""
        return objective([v.length_m for v in self.plan.vehicles], self.plan.alpha)[0]

    @property
    def cover_rects(self) -> tuple[Rect, ...]:
        """The cover's rectangles; none for the method views (a log's ``/cover`` layer is then empty)."""
        return () if self.cover is None else self.cover.rects

    def summary(self) -> str:
        p = self.plan
        busy = sum(1 for v in p.vehicles if len(v.waypoints) > 1)
        n = len(p.vehicles)
        sets = f"{self.stats.sets} sets, " if self.stats.sets else ""  # the views method plans no cover sets
        return (f"{n} vehicle{'s' if n != 1 else ''} ({busy} moving), {sets}makespan {p.makespan_m:.1f} m, "
                f"total {p.total_m:.1f} m, objective {self.objective:.1f}; {self.report.summary()}; "
                f"{self.stats.iterations} iterations in {self.stats.elapsed_s:.1f} s (seed {self.stats.seed})")
