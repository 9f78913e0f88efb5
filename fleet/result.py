"""What a fleet run produced: plans, replans, losses, coverage, and a summary."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fleet.dropout import Loss, Outage
from fleet.variants import Outcome
from mtusp.document import Plan

if TYPE_CHECKING:  # the loop's types: not loaded with a run's result
    from fleet.livesep import SeparationSummary
    from fleet.progress import StallRecord
    from fleet.readmit import Readmission
    from mtusp.area import Area


@dataclass(frozen=True, kw_only=True)
class PlanRecord:
    """One plan of the run: ``version`` counts from 1."""

    version: int
    reason: str  # "initial" | "dropout" | "topup"
    plan: Plan
    time_ns: int
    plan_seconds: float
    trigger: tuple[str, ...] = ()

    @property
    def makespan(self) -> float:
        """The plan's longest path in metres, as its document writes it (to the micrometre)."""
        return round(self.plan.objective.makespan_m, 6)


@dataclass(frozen=True, kw_only=True)
class ReplanRecord:
    """One replan: monotonic ns from the first loss it answers to every survivor holding its mission."""

    version: int
    reason: str
    lost: tuple[str, ...]
    survivors: tuple[str, ...]
    detected_ns: int
    started_ns: int
    held_ns: int
    plan_seconds: float
    failed: tuple[str, ...]
    unseen_cells: int
    track_index: dict = field(default_factory=dict)  # vehicle -> track length when the replan began
    held: tuple[str, ...] | None = None  # who holds this version (None: every survivor not in failed)
    readmitted: tuple[str, ...] = ()  # vehicles taken back that this replan gives work to

    @property
    def holders(self) -> tuple[str, ...]:
        """The survivors that hold this plan version (uploaded, verified, started)."""
        if self.held is not None:
            return self.held
        return tuple(v for v in self.survivors if v not in self.failed)

    def line(self) -> str:
        """What each survivor holds, truthfully: one line for the summary."""
        head = f"replan v{self.version} ({self.reason}"
        if self.lost:
            head += f", lost {', '.join(self.lost)}"
        if self.readmitted:
            head += f", re-admitted {', '.join(self.readmitted)}"
        head += "): "
        holders = self.holders
        missing = [v for v in self.survivors if v not in holders]
        if not holders:
            return head + (f"FAILED: no survivor holds it ({', '.join(missing)} keep their previous missions "
                           f"or were lost); planning {self.plan_seconds:.2f} s")
        text = f"{len(holders)} survivors hold new missions" if not missing else f"{', '.join(holders)} hold new missions"
        if self.lost:
            text += f" {self.latency_s:.2f} s after the loss"
        if missing:
            text += f"; {', '.join(missing)} do not (assignment failed)"
        return head + text + f" (planning {self.plan_seconds:.2f} s)"

    @property
    def latency_s(self) -> float:
        """Declared lost -> every survivor holds (uploaded, verified) its new mission."""
        return (self.held_ns - self.detected_ns) / 1e9


@dataclass(frozen=True, kw_only=True)
class RunResult:
    """The outcome of a run.

    ``outcome``: ``complete`` (every reachable free cell seen), ``no_vehicle_left``,
    ``incomplete`` (survivors finished, cells remain), ``replan_failed`` (the planner
    raised; the rovers keep their last missions), ``timeout``, ``stopped``, ``aborted`` (``mtusp fleet abort``) or ``interrupted`` (Ctrl-C, SIGTERM).
    Cell counts are over the target (free cells reachable from the starts).
    """

    outcome: Outcome
    coverage: float
    target_cells: int
    seen_cells: int
    unseen_cells: int
    unreachable_cells: int
    plans: tuple[PlanRecord, ...]
    replans: tuple[ReplanRecord, ...]
    losses: tuple
    ignored_signals: tuple[tuple[str, str], ...]
    tracks: dict = field(repr=False, default_factory=dict)
    seen: np.ndarray | None = field(repr=False, default=None)
    duration_s: float = 0.0
    driven_m: dict = field(default_factory=dict)
    message: str = ""
    stalls: tuple = ()  # fleet.progress.StallRecord: every stall, its recovery and how it ended
    readmissions: tuple = ()  # fleet.readmit.Readmission: lost vehicles taken back
    outages: tuple = ()  # fleet.dropout.Outage: the coordinator's own link down (monotonic ns)
    suppressed_signals: tuple[tuple[str, str], ...] = ()  # (vehicle, cause) set aside while our link was down
    separation: SeparationSummary | None = None  # least body gap, time held
    missing: tuple[tuple[str, str], ...] = ()  # (vehicle, why) of the scenario vehicles that never came up

    @property
    def ok(self) -> bool:
        return self.outcome == Outcome.COMPLETE

    @property
    def planned_makespan(self) -> float | None:
        return self.plans[0].makespan if self.plans else None

    @property
    def driven_makespan_m(self) -> float:
        return max(self.driven_m.values(), default=0.0)

    def summary_lines(self) -> list[str]:
        lines = [f"outcome: {self.outcome}: {self.message}",
                 f"coverage: {100 * self.coverage:.1f}% ({self.seen_cells}/{self.target_cells} reachable free cells)"]
        if self.unreachable_cells:
            lines.append(f"unreachable: {self.unreachable_cells} free cells no rover can reach (not counted)")
        if self.planned_makespan is not None:
            line = f"makespan planned: {self.planned_makespan:.1f} m (initial plan)"
            if len(self.plans) > 1 and self.plans[-1].makespan is not None:
                line += (f", {self.plans[-1].makespan:.1f} m more from where the survivors stood at "
                         f"plan v{self.plans[-1].version}")
            lines.append(line)
        lines.append(f"makespan driven (longest track): {self.driven_makespan_m:.1f} m in {self.duration_s:.1f} s wall")
        if self.separation is not None:
            lines.append(self.separation.line())
        for stall in self.stalls:
            lines.append(stall.line())
        missing = {v for v, _ in self.missing}
        for v, why in self.missing:
            lines.append(f"missing: {v} never came up: {why}")
        for loss in self.losses:
            if loss.vehicle not in missing:
                lines.append(f"lost: {loss.vehicle} by {loss.cause} ({loss.detail})")
        for o in self.outages:
            lines.append(f"own zenoh link down {o.duration_s:.2f} s: nobody declared lost meanwhile"
                         if o.duration_s is not None else "own zenoh link down at the end of the run")
        if self.suppressed_signals:
            lines.append(f"signals set aside while our own link was down: {len(self.suppressed_signals)}")
        for a in self.readmissions:
            lines.append(f"re-admitted: {a.vehicle} (lost by {a.lost_cause}) {a.away_s:.2f} s later at "
                         f"({a.x_m:.1f}, {a.y_m:.1f})"
                         + (f", given a share of the unseen in plan v{a.version}" if a.version else
                            ", but no replan gave it work (it kept its previous mission)"))
        for r in self.replans:
            lines.append(r.line())
        if self.ignored_signals:
            lines.append(f"ignored late/duplicate signals: {len(self.ignored_signals)}")
        return lines

    def to_json(self) -> dict:
        return {
            "outcome": self.outcome, "message": self.message, "coverage": self.coverage,
            "target_cells": self.target_cells, "seen_cells": self.seen_cells,
            "unseen_cells": self.unseen_cells, "unreachable_cells": self.unreachable_cells,
            "planned_makespan": self.planned_makespan,
            "last_plan_makespan": self.plans[-1].makespan if self.plans else None,
            "driven_makespan_m": self.driven_makespan_m,
            "driven_m": self.driven_m, "duration_s": self.duration_s,
            "losses": [{"vehicle": l.vehicle, "cause": l.cause, "detail": l.detail} for l in self.losses],
            "missing": [{"vehicle": v, "why": why} for v, why in self.missing],
            "replans": [{"version": r.version, "reason": r.reason, "lost": list(r.lost),
                         "survivors": list(r.survivors), "held": list(r.holders),
                         "readmitted": list(r.readmitted), "latency_s": r.latency_s,
                         "plan_seconds": r.plan_seconds, "failed": list(r.failed)} for r in self.replans],
            "readmissions": [{"vehicle": a.vehicle, "lost_cause": a.lost_cause, "away_s": a.away_s,
                              "x_m": a.x_m, "y_m": a.y_m, "version": a.version} for a in self.readmissions],
            "link_outages": [{"duration_s": o.duration_s} for o in self.outages],
            "suppressed_signals": [list(s) for s in self.suppressed_signals],
            "plans": [{"version": p.version, "reason": p.reason, "plan_seconds": p.plan_seconds,
                       "makespan": p.makespan} for p in self.plans],
            "ignored_signals": [list(s) for s in self.ignored_signals],
            "stalls": [s.to_json() for s in self.stalls],
            "separation": self.separation.to_json() if self.separation is not None else None,
        }


def _length(track: np.ndarray) -> float:
    if len(track) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(track, axis=0), axis=1).sum())


@dataclass(frozen=True, kw_only=True)
class RunRecord:
    """What happened in a run, handed over by the loop at its end: the input of :func:`summarize`.

    ``target`` and ``seen`` are cell masks of ``area`` (``seen`` may hold cells outside the
    target); ``tracks`` each vehicle's driven positions (metres, map frame);
    ``survivor_positions_m`` the last reported position of each vehicle still alive.
    """

    area: Area
    target: np.ndarray
    seen: np.ndarray
    tracks: dict[str, np.ndarray]
    plans: tuple[PlanRecord, ...]
    replans: tuple[ReplanRecord, ...]
    losses: tuple[Loss, ...]
    ignored_signals: tuple[tuple[str, str], ...]
    survivor_positions_m: dict[str, tuple[float, float]]
    duration_s: float
    replan_error: str = ""
    stalls: tuple[StallRecord, ...] = ()
    readmissions: tuple[Readmission, ...] = ()
    outages: tuple[Outage, ...] = ()
    suppressed_signals: tuple[tuple[str, str], ...] = ()
    waited_s: float | None = None
    """``no_vehicle_left``: how long the run waited for a lost rover to come back (None: none could)."""
    separation: SeparationSummary | None = None
    missing: tuple[tuple[str, str], ...] = ()
    """Scenario vehicles that never came up, and why (:mod:`fleet.diagnose`)."""
    allow_missing: bool = False


def _missing_text(record: RunRecord, outcome: str) -> str:
    """What the outcome says about vehicles that never came up ('' for none)."""
    if not record.missing:
        return ""
    named = "; ".join(f"{v} never came up ({why})" for v, why in record.missing)
    if not record.plans:
        return f"{named}; no rover was started (--allow-missing plans without it)"
    return f"planned without {', '.join(v for v, _ in record.missing)} (--allow-missing): {named}"


def _messages(unseen: int, replan_error: str, waited_s: float | None = None) -> dict[str, str]:
    waited = ("" if waited_s is None else
              f" and none was heard again within {waited_s:.1f} s of the last loss or of our own link's return")
    return {
        "complete": "every reachable free cell has been seen",
        "no_vehicle_left": f"every vehicle was lost{waited}; {unseen} reachable free cells remain unseen",
        "incomplete": f"the survivors finished their missions but {unseen} cells remain unseen",
        "timeout": f"time limit reached with {unseen} reachable free cells unseen",
        "stopped": f"stopped with {unseen} reachable free cells unseen",
        "interrupted": f"interrupted (Ctrl-C or a signal) with {unseen} reachable free cells unseen; "
                       "the bridges leave the rovers as their --on-end says (default: holding)",
        "aborted": f"aborted by the operator (mtusp fleet abort) with {unseen} reachable free cells unseen; "
                   "the rovers hold",
        "replan_failed": f"replanning failed ({replan_error}); {unseen} reachable free cells unseen",
    }


def _cut_off_cells(record: RunRecord) -> int:
    """Unseen target cells that no surviving vehicle can reach from where it stands."""
    from fleet.replan import snap_start
    from mtusp.grid import reachable_from_points

    area = record.area
    starts = [snap_start(area, x, y) for x, y in record.survivor_positions_m.values()]
    reach = reachable_from_points(area, starts) if starts else np.zeros_like(record.target)
    return int((record.target & ~record.seen & ~reach).sum())


def summarize(outcome: Outcome, record: RunRecord) -> RunResult:
    """The result of a run that ended with ``outcome``, from the record of what happened."""
    area, target = record.area, record.target
    seen = record.seen & target
    total, seen_cells = int(target.sum()), int(seen.sum())
    unseen = total - seen_cells
    unreachable = int(area.free.sum() - total)
    message = _messages(unseen, record.replan_error, record.waited_s).get(outcome, outcome)
    if record.missing and not record.plans:
        message = _missing_text(record, outcome)
    elif record.missing:
        message += "; " + _missing_text(record, outcome)
    if unseen and outcome != Outcome.COMPLETE and record.survivor_positions_m:
        cut_off = _cut_off_cells(record)
        if cut_off:
            message += f"; {cut_off} of them cannot be reached by any surviving rover"
    if unreachable:
        message += f"; {unreachable} free cells are unreachable from the rovers' starts"
    return RunResult(
        outcome=Outcome(outcome), coverage=1.0 if total == 0 else seen_cells / total, target_cells=total,
        seen_cells=seen_cells, unseen_cells=unseen, unreachable_cells=unreachable,
        plans=record.plans, replans=record.replans, losses=record.losses,
        ignored_signals=record.ignored_signals, tracks=record.tracks, seen=record.seen.copy(),
        duration_s=record.duration_s, driven_m={v: _length(t) for v, t in record.tracks.items()},
        message=message, stalls=tuple(record.stalls), readmissions=tuple(record.readmissions),
        outages=tuple(record.outages), suppressed_signals=tuple(record.suppressed_signals),
        separation=record.separation, missing=tuple(record.missing))
