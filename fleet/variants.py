"""The fleet's variants, one ``StrEnum`` each: why a vehicle was lost (:class:`Cause`), how a run
ended (:class:`Outcome`), why a stall was declared and how it ended (:class:`StallReason`,
:class:`StallOutcome`), why a plan was made (:class:`PlanReason`), how a wait cycle was broken
(:class:`DeadlockAction`) and what the coordinator's loop
is told through its queue (:class:`Signal`).

A member equals its string (``Cause.SILENCE == "silence"``), so the JSON on Zenoh, the MCAP
log and the CLI keep their values. A value that is none of them is refused where it enters
(an event or a record read back from JSON): ``Cause("lightning")`` raises
:class:`fleet.errors.RecordError` with one line naming the values expected.
"""

from __future__ import annotations

from enum import StrEnum

from fleet.errors import RecordError


class _Variant(StrEnum):
    """A StrEnum whose unknown value is a RecordError naming the known ones."""

    @classmethod
    def _missing_(cls, value):
        raise RecordError(f"{_WHAT.get(cls.__name__, cls.__name__)} {value!r} not understood: "
                          f"one of {', '.join(cls)} expected")


class Cause(_Variant):
    """The signal by which a vehicle was declared lost (:mod:`fleet.dropout`), each with what the
    coordinator makes of it: ``detail``, what its loss says when its signal says nothing more;
    ``given_up``, never taken back (heard all along and given up, or sent home: :data:`GIVEN_UP`);
    ``sends_home``, a detector's finding the coordinator answers by sending the rover home (RTL),
    the loss declared once the command went (:mod:`fleet.losses`)."""

    def __new__(cls, value: str, detail: str = "", given_up: bool = False, sends_home: bool = False):
        member = str.__new__(cls, value)
        member._value_ = value
        member.detail, member.given_up, member.sends_home = detail, given_up, sends_home
        return member

    LIVELINESS = "liveliness", "liveliness token gone"                      # its bridge's liveliness token went
    SILENCE = "silence"                                                     # no status for longer than status_timeout_s
    HEARTBEAT = "heartbeat", "bridge reports heartbeat lost"                # the bridge reports it lost
    ASSIGNMENT = "assignment"                                               # an assignment failed twice
    STALLED = "stalled", "", True         # alive but not progressing, recovery failed (fleet.progress); given up
    COLLISION = "collision", "the autopilot reports a collision or crash"   # a collision or crash report
    HOME = "home", "sent home (RTL) by the operator", True                  # the operator's RTL; given up
    BATTERY = "battery", "battery reserve reached", True, True   # fleet.battery; given up, sent home first


NETWORK_CAUSES = frozenset({Cause.LIVELINESS, Cause.SILENCE})
"""Causes our own link's trouble can fake: set aside while it is down or just back."""

GIVEN_UP = frozenset(c for c in Cause if c.given_up)
"""Causes never taken back: heard all along and given up (``stalled``), or sent home (by the
operator, ``home``, or at the battery reserve, ``battery``)."""


class Outcome(_Variant):
    """How a run ended (``fleet.result.RunResult.outcome``, the ``finished`` event)."""

    COMPLETE = "complete"                 # every reachable free cell seen
    INCOMPLETE = "incomplete"             # top-ups exhausted, or a vehicle never came up
    INTERRUPTED = "interrupted"           # Ctrl-C or a signal
    ABORTED = "aborted"                   # the operator's abort
    NO_VEHICLE_LEFT = "no_vehicle_left"   # every vehicle lost
    STOPPED = "stopped"                   # Coordinator.stop()
    TIMEOUT = "timeout"                   # run_timeout_s, or the plans' time
    REPLAN_FAILED = "replan_failed"       # the planner raised on a replan


class StallReason(_Variant):
    """Why a vehicle was found stalled (:mod:`fleet.progress`)."""

    NO_PROGRESS = "no_progress"
    OFF_PATH = "off_path"


class StallOutcome(_Variant):
    """How a stall ended: recovered, given up (lost), or still open when the run ended."""

    RECOVERED = "recovered"
    LOST = "lost"
    OPEN = "open"


class PlanReason(_Variant):
    """Why the coordinator made (or adopted) a plan version."""

    INITIAL = "initial"     # the first plan
    DROPOUT = "dropout"     # a vehicle was lost
    READMIT = "readmit"     # a lost vehicle was taken back
    DEADLOCK = "deadlock"   # a wait cycle of live separation: a back-off route, or a replan
    AREAS = "areas"         # an area was closed or opened
    TOPUP = "topup"         # every mission finished with cells unseen
    RESUME = "resume"       # a restarted coordinator took the fleet back and its held plans were not enough


class DeadlockAction(_Variant):
    """How live separation broke a wait cycle (the ``deadlock_broken`` event's ``action``)."""

    BACK_OFF = "back_off"   # the lower-ranked rover got a back-off route
    REPLAN = "replan"       # a replan was asked (a wait for a body that will not move)


class Signal(_Variant):
    """What the coordinator's loop is told through its queue besides a loss cause (:class:`Cause`):
    our own link changed, a lost rover is back, the operator aborted or closed/opened an area,
    live separation asks a rover to back off."""

    LINK = "link"
    READMIT = "readmit"
    ABORT = "abort"
    AREAS = "areas"
    REROUTE = "reroute"


_WHAT = {"Cause": "loss cause", "Outcome": "run outcome", "StallReason": "stall reason",
         "StallOutcome": "stall outcome", "PlanReason": "plan reason", "Signal": "loop signal",
         "DeadlockAction": "deadlock action"}
