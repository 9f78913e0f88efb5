"""What :func:`mtusp.plan` returns: the plan document with what it was planned on.

The plan document itself (:class:`~mtusp.document.Plan` and its parts) lives in
:mod:`mtusp.document`; the file format is described in docs/plan-format.md.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from mtusp.area import Area
from mtusp.cover import Cover
from mtusp.document import Objective, Plan, PlanStats, VehiclePlan, Verification
from mtusp.visibility import VerificationReport

__all__ = ["Objective", "Plan", "PlanResult", "PlanStats", "VehiclePlan", "Verification"]


@dataclass(frozen=True)
class PlanResult:
    """The plan, its objective value, its check, and what it was planned on.

    ``plan.verification`` is ``report`` as the document writes it (set from ``report``
    when the planner did not set it), so ``plan.to_json()`` is the whole plan file.
    """

    plan: Plan
    objective: float
    report: VerificationReport
    cover: Cover
    area: Area
    targets: np.ndarray = field(repr=False)
    stats: PlanStats
    reuse: object | None = field(default=None, repr=False, compare=False)
    """What a replan may reuse (``plan(..., reuse=result.reuse)``): the default method's set-up."""

    def __post_init__(self) -> None:
        if self.plan.verification is None:
            object.__setattr__(self, "plan", dataclasses.replace(self.plan,
                                                                 verification=Verification.from_report(self.report)))

    def summary(self) -> str:
        p = self.plan
        busy = sum(1 for v in p.vehicles if len(v.waypoints) > 1)
        n = len(p.vehicles)
        sets = f"{self.stats.sets} sets, " if self.stats.sets else ""  # the views method plans no cover sets
        return (f"{n} vehicle{'s' if n != 1 else ''} ({busy} moving), {sets}makespan {p.makespan_m:.1f} m, "
                f"total {p.total_m:.1f} m, objective {self.objective:.1f}; {self.report.summary()}; "
                f"{self.stats.iterations} iterations in {self.stats.elapsed_s:.1f} s (seed {self.stats.seed})")
