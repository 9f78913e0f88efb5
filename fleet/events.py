"""What the coordinator did or noticed: one frozen dataclass per kind of event.

Readers match on the type (``isinstance(ev, VehicleLost)``) and read typed fields. The JSON
form, published on ``mtusp/events`` and logged on ``/events``, is ``{"kind", "time_ns",
...fields}``, fields in declaration order; ``to_json()`` / :func:`event_from_json` are that
boundary. ``time_ns`` is the coordinator's wall clock (``time.time_ns()``); other times carry
their unit in the name (``plan_s``, ``latency_s``, ``upload_ms``, ``t_s`` since the run began).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from typing import Any, ClassVar, get_type_hints

from fleet.errors import RecordError
from fleet.eventbase import FleetEvent
from fleet.variants import Cause, DeadlockAction, Outcome, PlanReason, StallReason
from mission_io.paramchange import ParamChange


@dataclass(frozen=True, kw_only=True)
class Waiting(FleetEvent):
    """Waiting for every vehicle's bridge to be alive with a position: once when the run
    begins, then every few seconds with what is still missing and why."""

    kind: ClassVar[str] = "waiting"
    vehicles: tuple[str, ...]
    missing: tuple[str, ...] = ()      # not ready yet
    why: tuple[str, ...] = ()          # per missing vehicle: "no bridge", "no position yet"
    waited_s: float = 0.0
    timeout_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class FleetUp(FleetEvent):
    """The vehicles that came up (and those that did not) before the first plan."""

    kind: ClassVar[str] = "fleet_up"
    vehicles: tuple[str, ...]
    missing: tuple[str, ...] = ()


@dataclass(frozen=True, kw_only=True)
class PlanMade(FleetEvent):
    """Plan ``version`` adopted (``reason``: initial, dropout, topup) and how long planning took."""

    kind: ClassVar[str] = "plan"
    variants: ClassVar[dict[str, type]] = {"reason": PlanReason}
    version: int
    reason: PlanReason
    vehicles: tuple[str, ...]
    plan_s: float
    makespan: float | None = None  # metres


@dataclass(frozen=True, kw_only=True)
class AssignmentSent(FleetEvent):
    """A vehicle's part of plan ``version`` sent to its bridge (``attempt`` 1 or 2)."""

    kind: ClassVar[str] = "assign"
    vehicle: str
    version: int
    waypoints: int
    attempt: int


@dataclass(frozen=True, kw_only=True)
class AssignmentHeld(FleetEvent):
    """The bridge uploaded, verified and started the vehicle's mission of plan ``version``
    (``first_items`` of its ``items`` before the start: the rest goes up while it drives,
    :mod:`fleet.window`)."""

    kind: ClassVar[str] = "assigned"
    vehicle: str
    version: int
    items: int
    upload_ms: float
    first_items: int = 0


@dataclass(frozen=True, kw_only=True)
class ParamsChanged(FleetEvent):
    """The bridge set these autopilot parameters on the vehicle (:class:`mission_io.paramchange.ParamChange`
    each; ``[name, old, new]`` in its JSON)."""

    kind: ClassVar[str] = "params"
    vehicle: str
    changes: tuple[ParamChange, ...]

    def __post_init__(self) -> None:  # JSON gives [name, old, new] lists; numbers as floats
        object.__setattr__(self, "changes", tuple(ParamChange.of(c) for c in self.changes))

    def payload(self) -> dict[str, Any]:
        return {**super().payload(), "changes": [c.to_list() for c in self.changes]}


@dataclass(frozen=True, kw_only=True)
class AssignmentFailed(FleetEvent):
    """The assignment of plan ``version`` did not reach, or was refused by, the vehicle."""

    kind: ClassVar[str] = "assign_failed"
    vehicle: str
    version: int
    error: str
    attempt: int


@dataclass(frozen=True, kw_only=True)
class AssignmentDeferred(FleetEvent):
    """The assignment of plan ``version`` failed (``error``) while the coordinator's own link was
    down or just back: not the vehicle's loss; it is sent again when the link returns
    (:mod:`fleet.deferred`)."""

    kind: ClassVar[str] = "assign_deferred"
    vehicle: str
    version: int
    error: str


@dataclass(frozen=True, kw_only=True)
class VehicleLost(FleetEvent):
    """A vehicle declared lost, once: by which signal (``cause``), why, and ``t_s`` into the run."""

    kind: ClassVar[str] = "lost"
    variants: ClassVar[dict[str, type]] = {"cause": Cause}
    vehicle: str
    cause: Cause
    detail: str = ""
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class VehicleCollided(FleetEvent):
    """A vehicle's autopilot reported a collision or crash (its status' ``fault``: the mock fleet's
    "Collision with system N, centres D m apart", ArduPilot's "Crash: ..."), ``t_s`` into the run."""

    kind: ClassVar[str] = "collision"
    vehicle: str
    text: str
    x_m: float | None = None
    y_m: float | None = None
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class VehicleStalled(FleetEvent):
    """A vehicle alive but not progressing (``reason``: ``no_progress`` or ``off_path``) on its way
    to waypoint ``waypoint`` of plan ``version``, ``t_s`` into the run (see :mod:`fleet.progress`)."""

    kind: ClassVar[str] = "stalled"
    variants: ClassVar[dict[str, type]] = {"reason": StallReason}
    vehicle: str
    reason: StallReason
    detail: str
    version: int
    waypoint: int
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class RecoveryTried(FleetEvent):
    """A stalled vehicle told to drive on (``action`` ``skip``: from waypoint ``from_waypoint`` to
    ``to_waypoint``); ``ok`` whether its bridge did it, else ``error``."""

    kind: ClassVar[str] = "recovery"
    vehicle: str
    action: str
    version: int
    from_waypoint: int
    to_waypoint: int
    ok: bool
    error: str = ""
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class StallCleared(FleetEvent):
    """A stalled vehicle progresses again after its recovery (``detail``: how it showed)."""

    kind: ClassVar[str] = "recovered"
    vehicle: str
    version: int
    detail: str = ""
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class VehicleHeld(FleetEvent):
    """Live separation holds ``vehicle`` (a wait, not a stall): driving on, it would come within
    ``gap_m`` of ``blocker`` in ``in_s`` simulated seconds (:mod:`fleet.livesep`); ``method``: how its
    bridge held it (``pause_continue`` or ``mode``), or ``ok`` False and ``error``."""

    kind: ClassVar[str] = "hold"
    vehicle: str
    blocker: str = ""
    gap_m: float | None = None
    in_s: float | None = None
    detail: str = ""
    method: str = ""
    ok: bool = True
    error: str = ""
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class VehicleReleased(FleetEvent):
    """A held vehicle drives on (``detail``: why) after ``held_s`` wall seconds."""

    kind: ClassVar[str] = "release"
    vehicle: str
    held_s: float
    detail: str = ""
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class DeadlockBroken(FleetEvent):
    """A wait that could not end by itself (``vehicles`` each held for the next, or for a body that
    will not move) broken after ``waited_s``: ``moved`` got a new route (``action`` ``back_off``: plan
    ``version``, ``back_off_m`` back along its track out of ``other``'s corridor) or a replan was asked
    (``replan``)."""

    kind: ClassVar[str] = "deadlock_broken"
    variants: ClassVar[dict[str, type]] = {"action": DeadlockAction}
    vehicles: tuple[str, ...]
    moved: str
    other: str
    action: DeadlockAction
    version: int | None = None
    back_off_m: float | None = None
    waited_s: float = 0.0
    ok: bool = True
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class ReplanFailed(FleetEvent):
    """The planner raised on a replan; the rovers keep their last missions."""

    kind: ClassVar[str] = "replan_failed"
    variants: ClassVar[dict[str, type]] = {"reason": PlanReason}
    reason: PlanReason
    error: str


@dataclass(frozen=True, kw_only=True)
class Replanned(FleetEvent):
    """Plan ``version`` sent: ``held`` the vehicles that hold it (uploaded, verified, started),
    ``failed`` the survivors that do not (they drive their previous mission, or were lost while it
    was sent); ``latency_s`` from the loss to the last assignment's answer; ``readmitted`` the
    vehicles taken back that this replan gives work to."""

    kind: ClassVar[str] = "replanned"
    variants: ClassVar[dict[str, type]] = {"reason": PlanReason}
    version: int
    reason: PlanReason
    lost: tuple[str, ...]
    survivors: tuple[str, ...]
    latency_s: float
    plan_s: float
    unseen_cells: int
    failed: tuple[str, ...] = ()
    held: tuple[str, ...] = ()
    readmitted: tuple[str, ...] = ()


@dataclass(frozen=True, kw_only=True)
class LinkChanged(FleetEvent):
    """The coordinator's own Zenoh link: ``online`` (at the start, or back after ``down_s``) or
    down (no router or peer reachable: nobody is declared lost until it returns). ``routers``
    and ``peers`` are ``zid@locator``; ``grace_s`` the time the vehicles then have to reappear."""

    kind: ClassVar[str] = "link"
    online: bool
    mode: str = ""
    listening: tuple[str, ...] = ()
    routers: tuple[str, ...] = ()
    peers: tuple[str, ...] = ()
    down_s: float | None = None
    grace_s: float | None = None
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class VehicleReadmitted(FleetEvent):
    """A lost vehicle heard again (token back, fresh heartbeat) taken back into the run at
    (``x_m``, ``y_m``), ``away_s`` after it was lost; the next replan gives it a share of the unseen."""

    kind: ClassVar[str] = "readmitted"
    variants: ClassVar[dict[str, type]] = {"lost_cause": Cause}
    vehicle: str
    lost_cause: Cause
    away_s: float
    x_m: float
    y_m: float
    t_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class Progress(FleetEvent):
    """Every few seconds of a run: how much of the area has been seen, by how many rovers."""

    kind: ClassVar[str] = "progress"
    coverage: float
    seen_cells: int
    target_cells: int
    active: tuple[str, ...]
    elapsed_s: float


@dataclass(frozen=True, kw_only=True)
class OperatorCommanded(FleetEvent):
    """An operator's fleet command (:mod:`fleet.operator`) and what came of it."""

    kind: ClassVar[str] = "operator"
    action: str
    vehicles: tuple[str, ...]
    ok: bool
    message: str
    latency_s: float = 0.0


@dataclass(frozen=True, kw_only=True)
class Finished(FleetEvent):
    """The run ended with ``outcome`` (see ``fleet.result.RunResult``)."""

    kind: ClassVar[str] = "finished"
    variants: ClassVar[dict[str, type]] = {"outcome": Outcome}
    outcome: Outcome
    coverage: float
    unseen_cells: int
    unreachable_cells: int
    message: str = ""


@dataclass(frozen=True, kw_only=True)
class Resumed(FleetEvent):
    """The fleet taken back after a coordinator restart (``mtusp run --resume``, :mod:`fleet.takeback`):
    the first run's ``log``, the plan ``version`` the rovers ``kept`` driving untouched (no upload),
    ``replan`` why a new plan was needed ("" for none), what was seen (the first run's cells
    included) and ``taken_back_s``, from the coordinator's start to the fleet taken back."""

    kind: ClassVar[str] = "resumed"
    log: str
    version: int
    kept: tuple[str, ...] = ()
    replan: str = ""
    seen_cells: int = 0
    target_cells: int = 0
    taken_back_s: float = 0.0


EVENT_TYPES: dict[str, type[FleetEvent]] = {
    cls.kind: cls for cls in (Waiting, FleetUp, PlanMade, AssignmentSent, AssignmentHeld, AssignmentFailed,
                              AssignmentDeferred, ParamsChanged,
                              VehicleLost, VehicleCollided, VehicleStalled, RecoveryTried, StallCleared, VehicleHeld,
                              VehicleReleased, DeadlockBroken, ReplanFailed, Replanned,
                              LinkChanged, VehicleReadmitted, Progress, OperatorCommanded, Finished, Resumed)
}


def event_from_json(payload: bytes | str | dict) -> FleetEvent:
    """The typed event of a JSON payload; raises RecordError naming what is wrong.

    Unknown fields are ignored (a newer coordinator may add some); an unknown kind is refused.
    """
    try:
        data = dict(json.loads(payload) if not isinstance(payload, dict) else payload)
        kind = data.pop("kind")
        time_ns = int(data.pop("time_ns"))
    except (TypeError, ValueError, KeyError, AttributeError) as exc:
        raise RecordError(f"event payload not understood: {type(exc).__name__}: {exc}") from None
    cls = EVENT_TYPES.get(kind)
    if cls is None:
        raise RecordError(f"event kind {kind!r} not understood: one of {', '.join(EVENT_TYPES)} expected")
    hints = get_type_hints(cls)
    values = {}
    for f in fields(cls):
        if f.name in data:
            v = data[f.name]
            values[f.name] = tuple(v) if isinstance(v, list) and str(hints[f.name]).startswith("tuple") else v
    try:
        return cls(time_ns=time_ns, **{k: v for k, v in values.items() if k != "time_ns"})
    except TypeError as exc:
        raise RecordError(f"{kind} event payload: {exc}") from None
