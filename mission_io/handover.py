"""Handing a mission over to one vehicle: the sequence every path follows, written once.

1. the flavour check: the vehicle's heartbeat must name the flavour the mission is encoded for
   (:func:`check_flavour`; with ``match_flavour`` the mission is re-encoded for it instead);
2. the navigation settings the plan needs (``settings``, e.g. :func:`mission_io.navsettings.
   apply_nav_settings`; a vehicle that cannot drive the plan raises there and gets no mission);
3. a rover driving in AUTO is held (:func:`mission_io.protocol.hold_if_driving`): ArduPilot
   replaces items as they arrive and would drive a half-replaced mission;
4. the upload, verified (:func:`mission_io.protocol.upload_mission`);
5. ``fence`` (fence and rally points), which must hold before the rover drives;
6. the start (:func:`mission_io.protocol.start_mission`) when asked, or, with ``restart_held``,
   for a rover that was held for the replacement.

Used by :func:`mission_io.upload_many.upload_fleet` (``mtusp upload``) and by the fleet's bridge
(:mod:`fleet.bridge`). What was done is written into a :class:`Handover` as it happens, so a
caller still knows it after a step raised.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from mission_io.cancel import CANCELLED, Cancel
from mission_io.errors import MissionError, MissionState
from mission_io.items import Mission, with_flavour

if TYPE_CHECKING:
    from mission_io.exchanges import Progress
    from mission_io.link import MavLink
    from mission_io.navsettings import NavReport
    from mission_io.protocol import UploadResult

__all__ = ["Handover", "StepTiming", "check_flavour", "hand_over"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StepTiming:
    """The timing of each protocol step: seconds without progress before a resend, resends, and how
    long to wait for the vehicle's heartbeat."""

    timeout_s: float = 1.0
    retries: int = 5
    heartbeat_timeout_s: float = 3.0


@dataclass
class Handover:
    """What :func:`hand_over` did so far on one vehicle (filled in as each step ends)."""

    mission: Mission | None = None
    """The mission as uploaded (re-encoded for the vehicle's flavour with ``match_flavour``)."""
    nav: "NavReport | None" = None
    held: bool = False
    """The rover was driving in AUTO and was held for the new mission."""
    result: "UploadResult | None" = None
    fence: str = ""
    started: bool = False


def check_flavour(link: "MavLink", sysid: int, mission: Mission, *, vehicle: str, match_flavour: bool) -> Mission:
    """The mission to upload: ``mission`` when the vehicle's last heartbeat names its flavour (or none
    of ours, or none was heard yet: the steps after wait for it); re-encoded for the heartbeat's flavour
    with ``match_flavour``; otherwise a MissionError (the vehicle is left unchanged)."""
    hb = link.heartbeat(sysid)
    if hb is None or hb.flavour is None or hb.flavour == mission.flavour:
        return mission
    if match_flavour:
        return with_flavour(mission, hb.flavour)
    raise MissionError(vehicle, "upload", f"the vehicle's heartbeat says {hb.flavour}, the mission is encoded for "
                                          f"{mission.flavour} (--flavour auto matches each vehicle)",
                       mission_state=MissionState.UNCHANGED)


def hand_over(link: "MavLink", sysid: int, mission: Mission, *, vehicle: str, timing: StepTiming,
              done: Handover | None = None, match_flavour: bool = False,
              settings: Callable[[], "NavReport | None"] | None = None, start: bool = False,
              restart_held: bool = False, verify: bool = True, on_uploaded: Callable[[Handover], None] | None = None,
              fence: Callable[[], str] | None = None, progress: "Progress | None" = None,
              cancel: Cancel | None = None) -> Handover:
    """The sequence of the module doc on system ``sysid``; ``done`` (returned) records each step.

    ``on_uploaded(done)`` runs once the mission is up and verified, before the fence and the start.
    A ``cancel`` set before the hold stops the hand-over (nothing changed on the vehicle); set during
    the upload it ends it with no partial mission left (:func:`mission_io.protocol.upload_mission`);
    once the mission is up it only stops the fence and the start.
    """
    from mission_io.protocol import hold_if_driving, start_mission, upload_mission

    done = done if done is not None else Handover()
    step = dict(timeout_s=timing.timeout_s, retries=timing.retries, vehicle=vehicle,
                heartbeat_timeout_s=timing.heartbeat_timeout_s)
    mission = check_flavour(link, sysid, mission, vehicle=vehicle, match_flavour=match_flavour)
    done.mission = mission
    if settings is not None:
        done.nav = settings()
    if cancel is not None and cancel.cancelled:
        raise MissionError(vehicle, "upload", CANCELLED, mission_state=MissionState.UNCHANGED)
    done.held = hold_if_driving(link, sysid, flavour=mission.flavour, **step)
    done.result = upload_mission(link, sysid, mission, verify=verify, progress=progress, cancel=cancel, **step)
    if on_uploaded is not None:
        on_uploaded(done)
    if cancel is not None and cancel.cancelled:  # uploaded whole: an interrupt only stops what follows
        return done
    if fence is not None:
        done.fence = fence()
    if start or (restart_held and done.held):  # a rover held for the replacement drives on, from item 1
        start_mission(link, sysid, flavour=mission.flavour, **step)
        done.started = True
    return done
