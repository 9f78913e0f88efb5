"""One line of text per fleet event, as ``mtusp demo`` and ``mtusp run`` print them.

:func:`event_line` gives the line of an event of :mod:`fleet.events` (or the demo's
``FaultInjected``), None for an event the run does not print; the caller adds the time stamp.
A sub-line of a plan (what one rover holds, a recovery) starts with two spaces.
"""

from __future__ import annotations

from functools import cache
from typing import Callable

from fleet import events as e
from mtusp.app.demoevent import FaultInjected


def _waiting(ev) -> str:
    if ev.missing:
        return (f"waiting for {', '.join(f'{v} ({w})' for v, w in zip(ev.missing, ev.why))}: "
                f"{ev.waited_s:.0f} of {ev.timeout_s:.0f} s")
    return f"waiting for {', '.join(ev.vehicles)} to come up"


def _operator(ev) -> str:
    return (f"operator: fleet {ev.action}: {ev.message}" if ev.ok else
            f"operator: fleet {ev.action} refused: {ev.message}")


def _fleet_up(ev) -> str:
    return f"fleet up: {', '.join(ev.vehicles)}" + (f" (missing {list(ev.missing)})" if ev.missing else "")


def _plan_made(ev) -> str:
    return (f"plan v{ev.version} ({ev.reason}) for {', '.join(ev.vehicles)} in {ev.plan_s:.2f} s"
            + (f", makespan {ev.makespan:.1f} m" if ev.makespan is not None else ""))


def _held(ev) -> str:
    if ev.first_items and ev.first_items < ev.items:
        return (f"  {ev.vehicle} holds plan v{ev.version} (first {ev.first_items} of {ev.items} items, "
                f"upload {ev.upload_ms:.0f} ms; the rest while it drives)")
    return f"  {ev.vehicle} holds plan v{ev.version} ({ev.items} items, upload {ev.upload_ms:.0f} ms)"


def _assign_failed(ev) -> str:
    return f"  {ev.vehicle}: assignment v{ev.version} failed: {ev.error}"


def _deferred(ev) -> str:
    return (f"  {ev.vehicle}: assignment v{ev.version} deferred, not a loss: our own zenoh link is "
            f"down or just back ({ev.error}); sent again when it returns")


def _fault(ev) -> str:
    return f"demo: {'SIGSTOP' if ev.hang else 'SIGKILL'} {ev.vehicle} (autopilot and bridge)"


def _recovery(ev) -> str:
    return (f"  {ev.vehicle}: recovery: skip from waypoint {ev.from_waypoint} to {ev.to_waypoint}: "
            + ("done" if ev.ok else f"failed ({ev.error})"))


def _vehicle_held(ev) -> str:
    return f"{ev.vehicle} HELD {ev.detail}" + (f" ({ev.method})" if ev.ok else f": failed ({ev.error})")


def _deadlock(ev) -> str:
    how = (f"{ev.moved} backs off {ev.back_off_m:.1f} m to let {ev.other} pass (plan v{ev.version})"
           if ev.action == "back_off" else f"{ev.moved} waits for {ev.other}, which will not move: replan")
    return f"DEADLOCK {'/'.join(ev.vehicles)} after {ev.waited_s:.1f} s: {how}"


def _readmitted(ev) -> str:
    return (f"{ev.vehicle} RE-ADMITTED: heard again {ev.away_s:.2f} s after its loss ({ev.lost_cause}), "
            f"at ({ev.x_m:.1f}, {ev.y_m:.1f}); replanning with it")


def _progress(ev) -> str:
    return (f"seen {100 * ev.coverage:.1f}% ({ev.seen_cells}/{ev.target_cells} cells), "
            f"{len(ev.active)} rover{'s' if len(ev.active) != 1 else ''} driving")


def replanned_line(ev) -> str:
    """What each survivor of a replan holds, as the bridges confirmed it."""
    held = ev.held if ev.held or ev.failed else tuple(v for v in ev.survivors if v not in ev.failed)
    missing = [v for v in ev.survivors if v not in held]
    extra = f", re-admitted {', '.join(ev.readmitted)}" if ev.readmitted else ""
    if not held:
        return (f"replan v{ev.version} FAILED{extra}: no survivor holds it ({', '.join(missing)} keep their "
                f"previous missions or were lost; {ev.unseen_cells} cells left to see)")
    after = f" {ev.latency_s:.2f} s after the loss" if ev.lost else ""
    line = f"replanned v{ev.version}{extra}: survivors {', '.join(held)} hold new missions{after}"
    if missing:
        line += f"; {', '.join(missing)} do not (assignment failed)"
    return line + f" ({ev.unseen_cells} cells left to see)"


def link_line(ev) -> str:
    """The coordinator's own Zenoh link: where it listens and who it is connected to, or that it is down."""
    if not ev.online:
        return "zenoh link DOWN: no router or peer reachable; nobody is declared lost until it returns"
    where = (f"zenoh {ev.mode}: listening on {', '.join(ev.listening) or 'nothing'}; "
             f"routers {', '.join(ev.routers) or '-'}; peers {', '.join(ev.peers) or '-'}")
    if ev.down_s is not None:
        return f"zenoh link back after {ev.down_s:.2f} s ({where}); {ev.grace_s:g} s for the rovers to reappear"
    return where


def resumed_line(ev) -> str:
    """The fleet taken back after a coordinator restart: kept as it drives, or replanned and why."""
    seen = f"{ev.seen_cells}/{ev.target_cells} cells seen so far, the first run's included"
    if not ev.replan:
        return (f"resumed from {ev.log}: {', '.join(ev.kept)} drive plan v{ev.version} on, nothing re-uploaded; "
                f"{seen}; fleet taken back in {ev.taken_back_s:.2f} s")
    return (f"resumed from {ev.log}: replanned as v{ev.version} ({ev.replan}); {seen}; "
            f"fleet taken back in {ev.taken_back_s:.2f} s")


@cache
def _lines() -> tuple[tuple[type, Callable[..., str]], ...]:
    """(event class, its line) in the order they are tried."""
    return (
        (e.Waiting, _waiting), (e.OperatorCommanded, _operator), (e.FleetUp, _fleet_up), (e.PlanMade, _plan_made),
        (e.AssignmentHeld, _held), (e.AssignmentFailed, _assign_failed), (e.AssignmentDeferred, _deferred),
        (FaultInjected, _fault),
        (e.VehicleCollided, lambda ev: f"{ev.vehicle} COLLIDED: {ev.text}"),
        (e.VehicleStalled, lambda ev: f"{ev.vehicle} STALLED ({ev.reason}) towards waypoint {ev.waypoint}: "
                                      f"{ev.detail}"),
        (e.RecoveryTried, _recovery),
        (e.StallCleared, lambda ev: f"  {ev.vehicle} recovered ({ev.detail})"),
        (e.VehicleHeld, _vehicle_held),
        (e.VehicleReleased, lambda ev: f"  {ev.vehicle} released after {ev.held_s:.1f} s ({ev.detail})"),
        (e.DeadlockBroken, _deadlock),
        (e.VehicleLost, lambda ev: f"{ev.vehicle} LOST: {ev.cause} ({ev.detail})"),
        (e.Replanned, replanned_line), (e.LinkChanged, link_line), (e.VehicleReadmitted, _readmitted),
        (e.Progress, _progress), (e.Resumed, resumed_line),
        (e.Finished, lambda ev: f"finished: {ev.outcome}, coverage {100 * ev.coverage:.1f}%"),
    )


def event_line(ev) -> str | None:
    """The line the run prints for ``ev`` (without its time stamp), None if it prints none."""
    for cls, line in _lines():
        if isinstance(ev, cls):
            return line(ev)
    return None
