"""The MAVLink mission protocol, GCS side: upload, download, verify, clear, start.

Every call blocks until its exchange with one vehicle is over and is thread-safe per
target (a per-system lock on the link): several vehicles can be served at once from
several threads, over one shared link or one link each. The exchange itself runs on the
link's reader thread, which answers each ``MISSION_REQUEST`` the moment it arrives; the
calling thread only watches the clock: when a step sees no progress it resends the last
message, up to ``retries`` times, then fails naming the step and what it was waiting for. How
long a step waits follows the measured round trip to the vehicle (:mod:`mission_io.roundtrip`;
``timeout_s`` is the wait before anything was measured, and a quarter of the longest).

Autopilot differences handled here:

* ArduPilot answers ``MISSION_COUNT`` with the deprecated ``MISSION_REQUEST`` (float);
  we answer either request with ``MISSION_ITEM_INT``, which ArduPilot accepts.
* Items read back may be ``MISSION_ITEM`` (float) and ``*_INT`` frames come back as their
  non-INT numbers: verification compares frames modulo INT-ness and params as float32.
* ArduPilot ignores what is uploaded at seq 0 (home): verification skips it.
* ArduPilot NACKs an item it did not ask for with ``MAV_MISSION_INVALID_SEQUENCE`` but
  keeps the transfer going: after a resend of item k that means its request for k + 1 was
  lost, so the uploader sends k + 1 unasked instead of failing.
* A rejected or broken upload is not rolled back (ArduPilot replaces items as they arrive),
  so after any failure the vehicle's mission is unknown: by default the uploader clears it
  and says so in the error (``mission_state`` "cleared"), or says it is unknown.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from dataclasses import dataclass

from mission_io.autopilot import Autopilot, Mode, Step, autopilot_for, set_mode
from mission_io.cancel import CANCELLED, Cancel
from mission_io.errors import MissionError, MissionInputError, MissionState, MissionTimeoutError, NoHeartbeatError
from mission_io.exchanges import Clear, Command, Download, Exchange, Progress, Upload
from mission_io.flavour import Flavour, flavour_or_default
from mission_io.items import MAV_FRAME_MISSION, Mission, RawItem
from mission_io.link import MavLink, mavutil

__all__ = ["UploadResult", "upload_mission", "download_mission", "verify_mission", "clear_mission",
           "start_mission", "hold_if_driving", "is_driving", "set_current_item", "compare_missions", "Progress"]

log = logging.getLogger(__name__)
_M = mavutil.mavlink


@dataclass(frozen=True)
class UploadResult:
    """What an upload did. ``duration_ns`` includes the verification download."""

    vehicle: str
    sysid: int
    items: int
    verified: bool
    duration_ns: int
    resends: int
    float_requests: int
    """How many items the vehicle asked for with the deprecated MISSION_REQUEST (ArduPilot)."""
    ack_lost: bool
    """The final MISSION_ACK never came; success was established by reading the mission back."""


def _name(vehicle: str | None, sysid: int) -> str:
    return f"{vehicle} (system {sysid})" if vehicle else f"system {sysid}"


def _flavour(link: MavLink, sysid: int, flavour: str | None) -> Flavour:
    """``flavour`` (checked), else what the vehicle's last heartbeat says, else :data:`DEFAULT_FLAVOUR`."""
    hb = link.heartbeat(sysid)
    return flavour_or_default(flavour, hb.flavour if hb is not None else None)


def _autopilot(link: MavLink, sysid: int, flavour: str | None) -> Autopilot:
    """The :class:`~mission_io.autopilot.Autopilot` of ``flavour``, else of the vehicle's heartbeat."""
    return autopilot_for(_flavour(link, sysid, flavour))


def _check_timing(timeout_s: float, retries: int) -> None:
    if not (isinstance(timeout_s, (int, float)) and math.isfinite(timeout_s) and timeout_s > 0):
        raise MissionInputError(f"timeout_s={timeout_s!r} must be > 0")
    if not isinstance(retries, int) or retries < 0:
        raise MissionInputError(f"retries={retries!r} must be an integer >= 0")


def _compid(link: MavLink, sysid: int, who: str, step: str, heartbeat_timeout_s: float) -> int:
    try:
        return link.wait_heartbeat(sysid, heartbeat_timeout_s).compid
    except NoHeartbeatError:
        detail = f"within {heartbeat_timeout_s:g} s on {link.url}"
        hint = link.silence_hint(sysid).strip(" ()")
        raise MissionTimeoutError(who, step, f"no heartbeat from system {sysid}", mission_state=MissionState.UNCHANGED,
                                  detail=detail + (f"; {hint}" if hint else "")) from None


def _timeout_error(ex: Exchange, who: str, step: str, timeout_s: float, retries: int,
                   state: MissionState) -> MissionTimeoutError:
    hint = ex.link.silence_hint(ex.sysid).strip(" ()")
    detail = f"{retries + 1} tries in {ex.waited_s:.2g} s"
    if hint:
        detail += f"; {hint}"
    return MissionTimeoutError(who, step, f"timeout waiting for {ex.expect}", mission_state=state, detail=detail)


def upload_mission(link: MavLink, sysid: int, mission: Mission, *, timeout_s: float = 1.0, retries: int = 5,
                   verify: bool = True, progress: Progress | None = None, vehicle: str | None = None,
                   on_failure: str = "clear", heartbeat_timeout_s: float = 3.0,
                   cancel: Cancel | None = None) -> UploadResult:
    """Upload ``mission`` to system ``sysid``, then (``verify``) read it back and compare.

    Raises :class:`MissionError` (``MissionTimeoutError`` for timeouts) naming the vehicle,
    the step and the MAVLink result. After a failed upload the vehicle's mission is
    unknown; with ``on_failure="clear"`` (default) the uploader clears it and the error's
    ``mission_state`` says "cleared", with ``"leave"`` it says "unknown".

    ``cancel`` (a :class:`~mission_io.cancel.Cancel`): when it is set during the upload or its
    read-back, the exchange stops at once and the vehicle is left with no partial mission
    (:func:`_abandon`); the error's ``result`` is "interrupted".
    """
    _check_timing(timeout_s, retries)
    if on_failure not in ("clear", "leave"):
        raise MissionInputError(f"on_failure={on_failure!r} must be 'clear' or 'leave'")
    if not mission.items:
        raise MissionInputError(f"mission {mission.vehicle_id} has no items (use clear_mission)")
    who = _name(vehicle or mission.vehicle_id, sysid)
    t0 = time.monotonic_ns()
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, "upload", heartbeat_timeout_s)
        ex = Upload(link, sysid, compid, mission.items, progress)
        with _watching(cancel, ex):
            ended = ex.run(timeout_s, retries)
        if cancel is not None and cancel.cancelled:
            raise _abandon(link, sysid, compid, who, mission.flavour, timeout_s, retries)
        ack_lost = False
        if ended and ex.error is None and not ex.ack_lost:
            pass
        elif (not ended or ex.ack_lost) and ex.max_requested == ex.count - 1:
            # every item was asked for and sent; only the final ACK is missing. Reading the
            # mission back tells whether it arrived.
            log.warning("%s: no final MISSION_ACK; reading the mission back to decide", who)
            ack_lost = True
        else:
            if ended:
                err: MissionError = MissionError(who, "upload", ex.error or "?", detail=ex.detail)
            else:
                err = _timeout_error(ex, who, "upload", timeout_s, retries, MissionState.UNKNOWN)
            raise _after_failure(link, sysid, compid, err, on_failure, timeout_s, retries)
        verified = verify or ack_lost
        if verified:
            _verify(link, sysid, compid, who, mission, timeout_s, retries, on_failure, cancel)
    result = UploadResult(vehicle or mission.vehicle_id, sysid, len(mission.items), verified,
                          time.monotonic_ns() - t0, ex.resends, ex.float_requests, ack_lost)
    log.info("%s: %d items uploaded%s in %.1f ms (%d resends)", who, result.items,
             " and verified" if verified else "", result.duration_ns / 1e6, result.resends)
    return result


def _verify(link: MavLink, sysid: int, compid: int, who: str, mission: Mission, timeout_s: float, retries: int,
            on_failure: str, cancel: Cancel | None) -> None:
    """Read the mission back and compare; a failure raises (after the clear ``on_failure`` asks for)."""
    try:
        got = _download(link, sysid, compid, who, "verify", timeout_s, retries, None, cancel)
    except MissionError as exc:
        if cancel is not None and cancel.cancelled:
            raise _abandon(link, sysid, compid, who, mission.flavour, timeout_s, retries) from None
        exc = MissionError(who, "verify", exc.result, detail=exc.detail)
        raise _after_failure(link, sysid, compid, exc, on_failure, timeout_s, retries) from None
    problem = compare_missions(mission, got, _skip_home(link, sysid, mission))
    if problem:
        exc = MissionError(who, "verify", "read-back differs", detail=problem)
        raise _after_failure(link, sysid, compid, exc, on_failure, timeout_s, retries)


def _skip_home(link: MavLink, sysid: int, mission: Mission) -> bool:
    """Whether the vehicle ignores seq 0 (its home): as its heartbeat says, else as the mission is encoded."""
    hb = link.heartbeat(sysid)
    return autopilot_for(flavour_or_default(hb.flavour if hb is not None else None, mission.flavour)).home_at_seq0


def compare_missions(ours: Mission, theirs: list[RawItem] | tuple[RawItem, ...], skip_home: bool) -> str:
    """'' when the vehicle holds our mission; else what differs first (for error texts).

    ``current`` is ignored (the vehicle sets it), frames compare modulo INT-ness (and not
    at all for items in MAV_FRAME_MISSION, which have no coordinates), params as float32;
    with ``skip_home`` seq 0 is not compared (ArduPilot's home).
    """
    if len(theirs) != len(ours.items):
        return f"vehicle has {len(theirs)} items, we uploaded {len(ours.items)}"
    for a, b in zip(ours.items, theirs):
        if skip_home and a.seq == 0:
            continue
        # an item without coordinates (MAV_FRAME_MISSION: DO_CHANGE_SPEED...) has no frame
        # to keep; ArduPilot reads it back as MAV_FRAME_GLOBAL
        ignore = ("current", "frame") if a.frame == MAV_FRAME_MISSION else ("current",)
        diff = a.differences(b, ignore=ignore)
        if diff:
            return f"item {a.seq}: " + ", ".join(diff)
    return ""


CLEAR_PATIENCE_S = 10.0  # ArduPilot keeps an abandoned upload open for 8 s


def _after_failure(link: MavLink, sysid: int, compid: int, err: MissionError, on_failure: str,
                   timeout_s: float, retries: int) -> MissionError:
    """Clear the half-written mission if asked and possible; return the error to raise.

    ArduPilot writes an upload in place and refuses MISSION_CLEAR_ALL while its side of the
    upload is still open (until its own upload timeout, 8 s): the clear is asked again until
    the vehicle takes it or ``CLEAR_PATIENCE_S`` has passed, so that a failed upload does not
    leave a mixed mission behind when it can be helped.
    """
    state = MissionState.UNKNOWN
    # Even when the vehicle answered nothing, it may have taken our MISSION_COUNT and opened
    # its side of the upload: clear all the same, so that what it holds is known.
    if on_failure == "clear":
        deadline = time.monotonic() + CLEAR_PATIENCE_S
        while True:
            ex = Clear(link, sysid, compid)
            ran = ex.run(timeout_s, min(retries, 2))
            if ran and ex.error is None:
                state = MissionState.CLEARED
                break
            if time.monotonic() >= deadline:
                log.info("%s: clearing after the failed %s did not work either", err.vehicle, err.step)
                break
            log.info("%s: the vehicle refused the clear (%s); asking again", err.vehicle,
                     ex.error if ran else "no answer")
            time.sleep(0.5)
    cls = type(err)
    log.info("%s: %s failed (%s); mission %s", err.vehicle, err.step, err.result, state)
    return cls(err.vehicle, err.step, err.result, mission_state=state, detail=err.detail)


def _watching(cancel: Cancel | None, ex: Exchange):
    """While the block runs, a cancel ends ``ex`` at once."""
    return cancel.watch(lambda: ex.abort(CANCELLED)) if cancel is not None else contextlib.nullcontext()


def _abandon(link: MavLink, sysid: int, compid: int, who: str, flavour: str, timeout_s: float,
             retries: int) -> MissionError:
    """After a cancel mid-upload: leave no partial mission; return the error to raise.

    PX4 stores an upload only when its last item arrives: the old mission is still whole, and
    its side of the transfer times out by itself ("unchanged"). ArduPilot writes items in
    place, so the old mission is gone: a MISSION_COUNT of 0 from the same sender ends the open
    transfer and stores an empty mission at once (ArduPilot lets the sender of an open upload
    restart it); where that is not acknowledged, MISSION_CLEAR_ALL as after any failure.
    """
    autopilot = autopilot_for(flavour)
    if not autopilot.writes_in_place:
        log.info("%s: upload interrupted; %s keeps its previous mission until an upload completes", who,
                 autopilot.name)
        return MissionError(who, "upload", CANCELLED, mission_state=MissionState.UNCHANGED,
                            detail=f"{autopilot.name} keeps its previous mission")
    ex = Upload(link, sysid, compid, (), None)
    if ex.run(min(timeout_s, 0.5), min(retries, 2)) and ex.error is None:
        log.info("%s: upload interrupted; the partial mission was cleared (MISSION_COUNT 0)", who)
        return MissionError(who, "upload", CANCELLED, mission_state=MissionState.CLEARED)
    return _after_failure(link, sysid, compid, MissionError(who, "upload", CANCELLED), "clear",
                          min(timeout_s, 0.5), retries)


def _download(link: MavLink, sysid: int, compid: int, who: str, step: str, timeout_s: float,
              retries: int, progress: Progress | None, cancel: Cancel | None = None,
              mission_type: int = 0) -> list[RawItem]:
    window = _autopilot(link, sysid, None).read_window
    ex = Download(link, sysid, compid, progress, mission_type, window=window)
    with _watching(cancel, ex):
        ran = ex.run(timeout_s, retries)
    if not ran:
        raise _timeout_error(ex, who, step, timeout_s, retries, MissionState.UNCHANGED)
    if ex.error is not None:
        raise MissionError(who, step, ex.error, mission_state=MissionState.UNCHANGED)
    return ex.items


def download_mission(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 5,
                     vehicle: str | None = None, progress: Progress | None = None,
                     flavour: str | None = None, heartbeat_timeout_s: float = 3.0) -> Mission:
    """Read the mission of system ``sysid``. The flavour (home at seq 0 or not) comes from
    its heartbeat unless given; the vehicle id defaults to ``sys<N>``."""
    _check_timing(timeout_s, retries)
    if flavour is not None:
        flavour = Flavour(flavour)
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, "download", heartbeat_timeout_s)
        items = _download(link, sysid, compid, who, "download", timeout_s, retries, progress)
    return Mission(vehicle or f"sys{sysid}", _flavour(link, sysid, flavour), tuple(items))


def verify_mission(link: MavLink, sysid: int, mission: Mission, *, timeout_s: float = 1.0,
                   retries: int = 5, vehicle: str | None = None) -> str:
    """'' when system ``sysid`` holds ``mission``, else what differs; raises if unreadable."""
    got = download_mission(link, sysid, timeout_s=timeout_s, retries=retries,
                           vehicle=vehicle or mission.vehicle_id)
    return compare_missions(mission, list(got.items), _skip_home(link, sysid, mission))


def clear_mission(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 5,
                  vehicle: str | None = None, heartbeat_timeout_s: float = 3.0) -> None:
    """MISSION_CLEAR_ALL and wait for its MISSION_ACK."""
    _check_timing(timeout_s, retries)
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, "clear", heartbeat_timeout_s)
        ex = Clear(link, sysid, compid)
        if not ex.run(timeout_s, retries):
            raise _timeout_error(ex, who, "clear", timeout_s, retries, MissionState.UNKNOWN)
        if ex.error is not None:
            raise MissionError(who, "clear", ex.error, mission_state=MissionState.UNKNOWN)


def _command(link: MavLink, sysid: int, compid: int, who: str, step: str, command: int,
             params: tuple[float, ...], timeout_s: float, retries: int) -> None:
    ex = Command(link, sysid, compid, step, command, params)
    if not ex.run(timeout_s, retries):
        raise _timeout_error(ex, who, step, timeout_s, retries, MissionState.UNCHANGED)
    if ex.error is not None:
        raise MissionError(who, step, ex.error, mission_state=MissionState.UNCHANGED)


def _steps(link: MavLink, sysid: int, compid: int, who: str, steps: tuple[Step, ...], timeout_s: float,
           retries: int) -> None:
    """Send each :class:`~mission_io.autopilot.Step` in turn, each acknowledged."""
    for step in steps:
        _command(link, sysid, compid, who, step.name, step.command, step.params, timeout_s, retries)


def start_mission(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 3,
                  vehicle: str | None = None, flavour: str | None = None,
                  heartbeat_timeout_s: float = 3.0, first_item: int = 1) -> None:
    """Start the vehicle's mission from its first item (ArduPilot: from ``first_item``), each
    step acknowledged: the autopilot's :meth:`~mission_io.autopilot.Autopilot.start_steps`.

    ArduPilot: mode HOLD, current item ``first_item`` (1: the first after the home), arm, mode
    AUTO, MISSION_START (a rover already in AUTO would otherwise not restart a newly uploaded
    mission). PX4: arm, AUTO.MISSION, MISSION_START.
    """
    _check_timing(timeout_s, retries)
    if not isinstance(first_item, int) or first_item < 1:
        raise MissionInputError(f"first_item={first_item!r} must be an integer >= 1 (0 is the home)")
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, "start", heartbeat_timeout_s)
        _steps(link, sysid, compid, who, _autopilot(link, sysid, flavour).start_steps(first_item), timeout_s, retries)


def set_current_item(link: MavLink, sysid: int, seq: int, *, timeout_s: float = 1.0, retries: int = 3,
                     vehicle: str | None = None, heartbeat_timeout_s: float = 3.0) -> None:
    """Make mission item ``seq`` the current one (``MAV_CMD_DO_SET_MISSION_CURRENT``, acknowledged):
    a rover driving in AUTO turns to it at once (the items before it are skipped)."""
    _check_timing(timeout_s, retries)
    if not isinstance(seq, int) or seq < 0:
        raise MissionInputError(f"mission item seq={seq!r} must be an integer >= 0")
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, f"set current item {seq}", heartbeat_timeout_s)
        _command(link, sysid, compid, who, f"set current item {seq}", _M.MAV_CMD_DO_SET_MISSION_CURRENT,
                 (float(seq),), timeout_s, retries)


def is_driving(link: MavLink, sysid: int, flavour: str | None = None) -> bool:
    """Whether the vehicle's last heartbeat says armed and in AUTO (ArduPilot Rover mode 10,
    PX4 AUTO.MISSION): it is driving its mission (or holds at its end, still in AUTO)."""
    hb = link.heartbeat(sysid)
    if hb is None or not hb.armed:
        return False
    return autopilot_for(flavour_or_default(flavour, hb.flavour)).in_mode(hb.custom_mode, Mode.AUTO)


def hold_if_driving(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 3,
                    vehicle: str | None = None, flavour: str | None = None,
                    heartbeat_timeout_s: float = 3.0) -> bool:
    """Before a replacement mission goes up: a vehicle armed and in AUTO is switched to HOLD
    (ArduPilot; PX4: AUTO.LOITER), acknowledged, and True is returned; otherwise nothing is
    sent and False is returned.

    ArduPilot replaces mission items as they arrive and, in AUTO, restarts the command it
    drives for each one ("Auto mission changed, restarted command"), so a rover left in AUTO
    during an upload drives a half-replaced mission. Held, it waits; :func:`start_mission`
    then starts the new mission from item 1. A failed upload leaves it holding.
    """
    _check_timing(timeout_s, retries)
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, "set HOLD", heartbeat_timeout_s)
        autopilot = _autopilot(link, sysid, flavour)
        if not is_driving(link, sysid, autopilot.flavour):
            return False
        _steps(link, sysid, compid, who, (set_mode(autopilot, Mode.HOLD),), timeout_s, retries)
    log.info("%s: driving in AUTO: set to HOLD for the new mission", who)
    return True
