"""The MAVLink mission protocol, GCS side: upload, download, verify, clear, start.

Every call blocks until its exchange with one vehicle is over and is thread-safe per
target (a per-system lock on the link): several vehicles can be served at once from
several threads, over one shared link or one link each. The exchange itself runs on the
link's reader thread, which answers each ``MISSION_REQUEST`` the moment it arrives; the
calling thread only watches the clock: when a step sees no progress for ``timeout_s`` it
resends the last message, up to ``retries`` times, then fails naming the step and what it
was waiting for.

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

import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

from mission_io.errors import MissionError, MissionInputError, MissionTimeoutError, NoHeartbeatError
from mission_io.items import FLAVOURS, MAV_FRAME_MISSION, Mission, RawItem, deg_to_e7, is_global
from mission_io.link import MavLink, mavutil

__all__ = ["UploadResult", "upload_mission", "download_mission", "verify_mission", "clear_mission",
           "start_mission", "Progress"]

log = logging.getLogger(__name__)
_M = mavutil.mavlink
Progress = Callable[[str, int, int], None]  # (step, done, total), called on the reader thread

MAV_MISSION_ACCEPTED = 0
MAV_MISSION_INVALID_SEQUENCE = 13
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5
ROVER_MODE_AUTO = 10  # ArduPilot Rover custom mode
PX4_MAIN_MODE_AUTO, PX4_SUB_MODE_AUTO_MISSION = 4, 4


def _enum_name(enum: str, value: int) -> str:
    entry = _M.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum} {value}"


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


class _Exchange:
    """One protocol exchange with one system; ``on_msg`` runs on the reader thread."""

    step = "exchange"

    def __init__(self, link: MavLink, sysid: int, compid: int, progress: Progress | None) -> None:
        self.link = link
        self.sysid = sysid
        self.compid = compid
        self.progress_cb = progress
        self.lock = threading.Lock()
        self.done = threading.Event()
        self.error: str | None = None  # MAVLink result name when the vehicle refused
        self.detail = ""
        self.progress = 0
        self.last_t = time.monotonic()
        self.heard = False  # any reply to this exchange
        self.resends = 0
        self.expect = ""

    def _for_us(self, msg: Any) -> bool:
        target = getattr(msg, "target_system", 0)
        return target in (0, self.link.source_system) and getattr(msg, "mission_type", 0) == 0

    def _advance(self) -> None:
        self.progress += 1
        self.last_t = time.monotonic()

    def _finish(self, error: str | None = None, detail: str = "") -> None:
        self.error = error
        self.detail = detail
        self.done.set()

    def start(self) -> None:
        raise NotImplementedError

    def resend(self) -> None:
        raise NotImplementedError

    def on_msg(self, msg: Any) -> None:
        raise NotImplementedError

    def run(self, timeout_s: float, retries: int) -> bool:
        """Drive the exchange; True when it ended (ok or refused), False on timeout."""
        handle = self.link.subscribe(self.sysid, self._guarded)
        try:
            with self.lock:
                self.last_t = time.monotonic()
                self.start()
            seen, misses = -1, 0
            while not self.done.is_set():
                left = self.last_t + timeout_s - time.monotonic()
                if left > 0:
                    self.done.wait(left)
                    continue
                with self.lock:
                    if self.done.is_set():
                        break
                    if self.progress != seen:
                        seen, misses = self.progress, 0
                    misses += 1
                    if misses > retries:
                        return False
                    if self.link.closed:
                        return False
                    self.resends += 1
                    log.debug("system %d: %s: no %s after %.3g s, resending (%d/%d)", self.sysid,
                              self.step, self.expect, timeout_s, misses, retries)
                    self.resend()
                    self.last_t = time.monotonic()
            return True
        finally:
            self.link.unsubscribe(handle)

    def _guarded(self, msg: Any) -> None:
        if self.done.is_set():
            return
        with self.lock:
            if not self.done.is_set():
                self.on_msg(msg)


class _Upload(_Exchange):
    step = "upload"

    def __init__(self, link: MavLink, sysid: int, compid: int, items: tuple[RawItem, ...],
                 progress: Progress | None) -> None:
        super().__init__(link, sysid, compid, progress)
        mav = link.mav
        self.count = len(items)
        self.msgs = [mav.mission_item_int_encode(sysid, compid, i.seq, i.frame, i.command, i.current,
                                                 i.autocontinue, i.param1, i.param2, i.param3, i.param4,
                                                 i.x, i.y, i.z, 0) for i in items]
        self.count_msg = mav.mission_count_encode(sysid, compid, self.count, 0)
        self.max_requested = -1
        self.last_sent = -1
        self.float_requests = 0
        self.expect = "MISSION_REQUEST 0"

    def start(self) -> None:
        self.link.send(self.count_msg)

    def resend(self) -> None:
        if self.last_sent < 0:
            self.link.send(self.count_msg)
        else:
            self.link.send(self.msgs[self.last_sent])

    def on_msg(self, msg: Any) -> None:
        mtype = msg.get_type()
        if mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            if not self._for_us(msg):
                return
            seq = msg.seq
            self.heard = True
            if not 0 <= seq < self.count:
                log.debug("system %d asked for item %d of %d; ignored", self.sysid, seq, self.count)
                return
            if mtype == "MISSION_REQUEST":
                self.float_requests += 1
            self.link.send(self.msgs[seq])
            self.last_sent = seq
            if seq > self.max_requested:
                self.max_requested = seq
                self._advance()
                self.expect = f"MISSION_REQUEST {seq + 1}" if seq + 1 < self.count else "MISSION_ACK"
                if self.progress_cb:
                    self.progress_cb("upload", seq + 1, self.count)
        elif mtype == "MISSION_ACK":
            if not self._for_us(msg):
                return
            self.heard = True
            if msg.type == MAV_MISSION_INVALID_SEQUENCE:
                # ArduPilot's answer to an item it did not ask for: not the end of the
                # transfer. After a resend of item k it means k arrived and the request for
                # k + 1 was lost: send k + 1 unasked (ArduPilot takes the item it expects).
                log.debug("system %d: MAV_MISSION_INVALID_SEQUENCE after item %d", self.sysid, self.last_sent)
                if 0 <= self.last_sent == self.max_requested and self.last_sent + 1 < self.count:
                    self.last_sent += 1
                    self.link.send(self.msgs[self.last_sent])
            elif msg.type == MAV_MISSION_ACCEPTED:
                if self.max_requested == self.count - 1:
                    self._finish()
                else:  # a stale ACK (a retry of an earlier exchange): not ours
                    log.debug("system %d: MISSION_ACK accepted after %d of %d items; ignored",
                              self.sysid, self.max_requested + 1, self.count)
            else:
                where = (f"on item {self.max_requested}" if self.max_requested >= 0
                         else "on MISSION_COUNT")
                self._finish(_enum_name("MAV_MISSION_RESULT", msg.type), where)


class _Download(_Exchange):
    step = "download"

    def __init__(self, link: MavLink, sysid: int, compid: int, progress: Progress | None) -> None:
        super().__init__(link, sysid, compid, progress)
        self.count = -1
        self.items: list[RawItem] = []
        self.expect = "MISSION_COUNT"
        self.list_msg = link.mav.mission_request_list_encode(sysid, compid, 0)

    def start(self) -> None:
        self.link.send(self.list_msg)

    def _request_next(self) -> None:
        self.link.send(self.link.mav.mission_request_int_encode(self.sysid, self.compid, len(self.items), 0))

    def resend(self) -> None:
        if self.count < 0:
            self.link.send(self.list_msg)
        else:
            self._request_next()

    def _complete(self) -> None:
        self.link.send(self.link.mav.mission_ack_encode(self.sysid, self.compid, MAV_MISSION_ACCEPTED, 0))
        self._finish()

    def on_msg(self, msg: Any) -> None:
        mtype = msg.get_type()
        if mtype == "MISSION_COUNT" and self._for_us(msg):
            self.heard = True
            if self.count >= 0:
                return  # a duplicate answer to a resent MISSION_REQUEST_LIST
            self.count = msg.count
            self._advance()
            if self.count == 0:
                self._complete()
                return
            self.expect = "MISSION_ITEM_INT 0"
            self._request_next()
        elif mtype in ("MISSION_ITEM_INT", "MISSION_ITEM") and self._for_us(msg):
            self.heard = True
            if self.count < 0 or msg.seq != len(self.items):
                return  # duplicate or out of order: the resend asks again
            if mtype == "MISSION_ITEM" and is_global(msg.frame):
                x, y = deg_to_e7(msg.x), deg_to_e7(msg.y)
            else:
                x, y = int(msg.x), int(msg.y)
            self.items.append(RawItem(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue,
                                      msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z, 0))
            self._advance()
            if self.progress_cb:
                self.progress_cb("download", len(self.items), self.count)
            if len(self.items) == self.count:
                self._complete()
            else:
                self.expect = f"MISSION_ITEM_INT {len(self.items)}"
                self._request_next()
        elif mtype == "MISSION_ACK" and self._for_us(msg) and msg.type != MAV_MISSION_ACCEPTED:
            self.heard = True
            self._finish(_enum_name("MAV_MISSION_RESULT", msg.type))


class _Clear(_Exchange):
    step = "clear"

    def __init__(self, link: MavLink, sysid: int, compid: int) -> None:
        super().__init__(link, sysid, compid, None)
        self.expect = "MISSION_ACK"
        self.msg = link.mav.mission_clear_all_encode(sysid, compid, 0)

    def start(self) -> None:
        self.link.send(self.msg)

    resend = start

    def on_msg(self, msg: Any) -> None:
        if msg.get_type() == "MISSION_ACK" and self._for_us(msg):
            self.heard = True
            self._finish(None if msg.type == MAV_MISSION_ACCEPTED
                         else _enum_name("MAV_MISSION_RESULT", msg.type))


class _Command(_Exchange):
    def __init__(self, link: MavLink, sysid: int, compid: int, step: str, command: int,
                 params: tuple[float, ...]) -> None:
        super().__init__(link, sysid, compid, None)
        self.step = step
        self.command = command
        self.params = tuple(params) + (0.0,) * (7 - len(params))
        self.confirmation = 0
        self.expect = f"COMMAND_ACK for {_enum_name('MAV_CMD', command)}"

    def start(self) -> None:
        self.link.send(self.link.mav.command_long_encode(self.sysid, self.compid, self.command,
                                                         self.confirmation, *self.params))

    def resend(self) -> None:
        self.confirmation = min(self.confirmation + 1, 255)
        self.start()

    def on_msg(self, msg: Any) -> None:
        if msg.get_type() != "COMMAND_ACK" or msg.command != self.command:
            return
        if getattr(msg, "target_system", 0) not in (0, self.link.source_system):
            return
        self.heard = True
        if msg.result == MAV_RESULT_IN_PROGRESS:
            self._advance()
        elif msg.result == MAV_RESULT_ACCEPTED:
            self._finish()
        else:
            self._finish(_enum_name("MAV_RESULT", msg.result))


# -- public API ------------------------------------------------------------------------------
def _name(vehicle: str | None, sysid: int) -> str:
    return f"{vehicle} (system {sysid})" if vehicle else f"system {sysid}"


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
        raise MissionTimeoutError(who, step, f"no heartbeat from system {sysid}", mission_state="unchanged",
                                  detail=detail + (f"; {hint}" if hint else "")) from None


def _timeout_error(ex: _Exchange, who: str, step: str, timeout_s: float, retries: int,
                   state: str) -> MissionTimeoutError:
    hint = ex.link.silence_hint(ex.sysid).strip(" ()")
    detail = f"{retries + 1} tries of {timeout_s:g} s"
    if hint:
        detail += f"; {hint}"
    return MissionTimeoutError(who, step, f"timeout waiting for {ex.expect}", mission_state=state, detail=detail)


def upload_mission(link: MavLink, sysid: int, mission: Mission, *, timeout_s: float = 1.0, retries: int = 5,
                   verify: bool = True, progress: Progress | None = None, vehicle: str | None = None,
                   on_failure: str = "clear", heartbeat_timeout_s: float = 3.0) -> UploadResult:
    """Upload ``mission`` to system ``sysid``, then (``verify``) read it back and compare.

    Raises :class:`MissionError` (``MissionTimeoutError`` for timeouts) naming the vehicle,
    the step and the MAVLink result. After a failed upload the vehicle's mission is
    unknown; with ``on_failure="clear"`` (default) the uploader clears it and the error's
    ``mission_state`` says "cleared", with ``"leave"`` it says "unknown".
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
        ex = _Upload(link, sysid, compid, mission.items, progress)
        ended = ex.run(timeout_s, retries)
        ack_lost = False
        if ended and ex.error is None:
            pass
        elif not ended and ex.max_requested == ex.count - 1:
            # every item was asked for and sent; only the final ACK is missing. Reading the
            # mission back tells whether it arrived.
            log.warning("%s: no final MISSION_ACK; reading the mission back to decide", who)
            ack_lost = True
        else:
            if ended:
                err: MissionError = MissionError(who, "upload", ex.error or "?", detail=ex.detail)
            else:
                err = _timeout_error(ex, who, "upload", timeout_s, retries, "unknown")
            raise _after_failure(link, sysid, compid, err, on_failure, ex.heard, timeout_s, retries)
        verified = False
        if verify or ack_lost:
            try:
                got = _download(link, sysid, compid, who, "verify", timeout_s, retries, None)
            except MissionError as exc:
                exc = MissionError(who, "verify", exc.result, detail=exc.detail)
                raise _after_failure(link, sysid, compid, exc, on_failure, True, timeout_s, retries) from None
            problem = compare_missions(mission, got, _skip_home(link, sysid, mission))
            if problem:
                exc = MissionError(who, "verify", "read-back differs", detail=problem)
                raise _after_failure(link, sysid, compid, exc, on_failure, True, timeout_s, retries)
            verified = True
    result = UploadResult(vehicle or mission.vehicle_id, sysid, len(mission.items), verified,
                          time.monotonic_ns() - t0, ex.resends, ex.float_requests, ack_lost)
    log.info("%s: %d items uploaded%s in %.1f ms (%d resends)", who, result.items,
             " and verified" if verified else "", result.duration_ns / 1e6, result.resends)
    return result


def _skip_home(link: MavLink, sysid: int, mission: Mission) -> bool:
    hb = link.heartbeat(sysid)
    if hb is not None and hb.flavour is not None:
        return hb.flavour == "ardupilot"
    return mission.flavour == "ardupilot"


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


def _after_failure(link: MavLink, sysid: int, compid: int, err: MissionError, on_failure: str,
                   heard: bool, timeout_s: float, retries: int) -> MissionError:
    """Clear the half-written mission if asked and possible; return the error to raise."""
    state = "unknown"
    if on_failure == "clear" and heard:
        ex = _Clear(link, sysid, compid)
        if ex.run(timeout_s, min(retries, 2)) and ex.error is None:
            state = "cleared"
        else:
            log.info("%s: clearing after the failed %s did not work either", err.vehicle, err.step)
    cls = type(err)
    log.info("%s: %s failed (%s); mission %s", err.vehicle, err.step, err.result, state)
    return cls(err.vehicle, err.step, err.result, mission_state=state, detail=err.detail)


def _download(link: MavLink, sysid: int, compid: int, who: str, step: str, timeout_s: float,
              retries: int, progress: Progress | None) -> list[RawItem]:
    ex = _Download(link, sysid, compid, progress)
    if not ex.run(timeout_s, retries):
        raise _timeout_error(ex, who, step, timeout_s, retries, "unchanged")
    if ex.error is not None:
        raise MissionError(who, step, ex.error, mission_state="unchanged")
    return ex.items


def download_mission(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 5,
                     vehicle: str | None = None, progress: Progress | None = None,
                     flavour: str | None = None, heartbeat_timeout_s: float = 3.0) -> Mission:
    """Read the mission of system ``sysid``. The flavour (home at seq 0 or not) comes from
    its heartbeat unless given; the vehicle id defaults to ``sys<N>``."""
    _check_timing(timeout_s, retries)
    if flavour is not None and flavour not in FLAVOURS:
        raise MissionInputError(f"flavour={flavour!r} is not one of {FLAVOURS}")
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, "download", heartbeat_timeout_s)
        items = _download(link, sysid, compid, who, "download", timeout_s, retries, progress)
    hb = link.heartbeat(sysid)
    flavour = flavour or (hb.flavour if hb is not None and hb.flavour else "px4")
    return Mission(vehicle or f"sys{sysid}", flavour, tuple(items))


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
        ex = _Clear(link, sysid, compid)
        if not ex.run(timeout_s, retries):
            raise _timeout_error(ex, who, "clear", timeout_s, retries, "unknown")
        if ex.error is not None:
            raise MissionError(who, "clear", ex.error, mission_state="unknown")


def _command(link: MavLink, sysid: int, compid: int, who: str, step: str, command: int,
             params: tuple[float, ...], timeout_s: float, retries: int) -> None:
    ex = _Command(link, sysid, compid, step, command, params)
    if not ex.run(timeout_s, retries):
        raise _timeout_error(ex, who, step, timeout_s, retries, "unchanged")
    if ex.error is not None:
        raise MissionError(who, step, ex.error, mission_state="unchanged")


def start_mission(link: MavLink, sysid: int, *, timeout_s: float = 1.0, retries: int = 3,
                  vehicle: str | None = None, flavour: str | None = None,
                  heartbeat_timeout_s: float = 3.0) -> None:
    """Arm, set AUTO (PX4: AUTO.MISSION) and send MAV_CMD_MISSION_START, each acknowledged."""
    _check_timing(timeout_s, retries)
    who = _name(vehicle, sysid)
    with link.target_lock(sysid):
        compid = _compid(link, sysid, who, "start", heartbeat_timeout_s)
        hb = link.heartbeat(sysid)
        flavour = flavour or (hb.flavour if hb is not None and hb.flavour else "ardupilot")
        if flavour == "ardupilot":
            mode = (float(_M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(ROVER_MODE_AUTO))
        else:
            mode = (float(_M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(PX4_MAIN_MODE_AUTO),
                    float(PX4_SUB_MODE_AUTO_MISSION))
        _command(link, sysid, compid, who, "arm", _M.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,), timeout_s, retries)
        _command(link, sysid, compid, who, "set AUTO", _M.MAV_CMD_DO_SET_MODE, mode, timeout_s, retries)
        _command(link, sysid, compid, who, "start", _M.MAV_CMD_MISSION_START, (0.0, 0.0), timeout_s, retries)
