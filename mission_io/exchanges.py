"""The mission protocol's exchanges with one vehicle, as state machines.

Each exchange (:class:`Upload`, :class:`Download`, :class:`Clear`, :class:`Command`) gets
the vehicle's messages on the link's reader thread (``on_msg``) and answers at once; the
calling thread runs :meth:`Exchange.run`, which only watches the clock: a step without its
answer is resent, up to ``retries`` times. How long a step waits follows the link
(:mod:`mission_io.roundtrip`): the measured round trip to the vehicle plus its deviation, backed off
after a timeout, within [min(``timeout_s``, 0.1 s), 4 x ``timeout_s``]; on loopback with loss a lost
message is resent after 0.1 s, over a 600 ms round trip nothing is resent before its answer could
come. Only answers to a message sent once measure the round trip (Karn's rule). A download asks for
up to the autopilot's ``read_window`` items at once. The public calls around them are in
:mod:`mission_io.protocol`.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Callable

from mission_io.items import RawItem, deg_to_e7, is_global
from mission_io.link import MavLink, mavutil

__all__ = ["Exchange", "Upload", "Download", "Clear", "Command", "enum_name", "Progress"]

log = logging.getLogger(__name__)
_M = mavutil.mavlink
Progress = Callable[[str, int, int], None]  # (step, done, total), called on the reader thread

MAV_MISSION_ACCEPTED = 0
MAV_MISSION_INVALID_SEQUENCE = 13
MAV_MISSION_ERROR = 1
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5


def enum_name(enum: str, value: int) -> str:
    entry = _M.enums.get(enum, {}).get(value)
    return entry.name if entry is not None else f"{enum} {value}"


class Exchange:
    """One protocol exchange with one system; ``on_msg`` runs on the reader thread."""

    step = "exchange"

    def __init__(self, link: MavLink, sysid: int, compid: int, progress: Progress | None,
                 mission_type: int = 0) -> None:
        self.mission_type = mission_type  # MAV_MISSION_TYPE: 0 mission, 1 fence, 2 rally
        self.link = link
        self.sysid = sysid
        self.compid = compid
        self.rtt = link.round_trip(sysid)   # this vehicle's round-trip estimate, sampled by the answers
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
        self.waited_s = 0.0  # time spent waiting for answers that did not come (for error texts)
        self._probe_t: float | None = None  # when the message now awaiting its answer went, if sent once
        self._resent_t: float | None = None  # when the step's last resend went (None: not resent)

    def _for_us(self, msg: Any) -> bool:
        target = getattr(msg, "target_system", 0)
        return target in (0, self.link.source_system) and getattr(msg, "mission_type", 0) == self.mission_type

    def _sent(self) -> None:
        """A new message that awaits an answer went out (its answer measures the round trip)."""
        self._probe_t = time.monotonic()
        self._resent_t = None

    def _answered(self, now: float) -> None:
        if self._probe_t is not None:
            self.rtt.sample(now - self._probe_t)
        elif self._resent_t is not None:
            self.rtt.answered_resend(now - self._resent_t)
        self._probe_t = self._resent_t = None

    def _advance(self) -> None:
        now = time.monotonic()
        self._answered(now)
        self.progress += 1
        self.last_t = now

    def _finish(self, error: str | None = None, detail: str = "") -> None:
        self._answered(time.monotonic())
        self.error = error
        self.detail = detail
        self.done.set()

    def abort(self, error: str) -> None:
        """End the exchange from another thread (a cancel): :meth:`run` returns True with ``error``."""
        with self.lock:
            if not self.done.is_set():
                self._probe_t = self._resent_t = None  # not an answer
                self._finish(error)

    def start(self) -> None:
        raise NotImplementedError

    def resend(self) -> None:
        raise NotImplementedError

    def on_msg(self, msg: Any) -> None:
        raise NotImplementedError

    def run(self, timeout_s: float, retries: int) -> bool:
        """Drive the exchange; True when it ended (ok or refused), False on timeout."""
        handle = self.link.subscribe(self.sysid, self._guarded)
        rtt = self.rtt
        try:
            with self.lock:
                self.last_t = time.monotonic()
                self.start()
                self._sent()
            seen, misses = -1, 0
            while not self.done.is_set():
                wait = rtt.wait_s(timeout_s)
                left = self.last_t + wait - time.monotonic()
                if left > 0:
                    self.done.wait(left)
                    continue
                with self.lock:
                    if self.done.is_set():
                        break
                    if self.progress != seen:
                        seen, misses = self.progress, 0
                    misses += 1
                    self.waited_s += wait
                    rtt.timed_out(wait)
                    if misses > retries or self.link.closed:
                        return False
                    self.resends += 1
                    log.debug("system %d: %s: no %s after %.3g s, resending (%d/%d)", self.sysid,
                              self.step, self.expect, wait, misses, retries)
                    self._probe_t = None  # an answer now may be to either copy
                    self.resend()
                    self.last_t = self._resent_t = time.monotonic()
            return True
        finally:
            self.link.unsubscribe(handle)

    def _guarded(self, msg: Any) -> None:
        if self.done.is_set():
            return
        with self.lock:
            if not self.done.is_set():
                self.on_msg(msg)


class Upload(Exchange):
    step = "upload"

    def __init__(self, link: MavLink, sysid: int, compid: int, items: tuple[RawItem, ...],
                 progress: Progress | None, mission_type: int = 0) -> None:
        super().__init__(link, sysid, compid, progress, mission_type)
        mav = link.mav
        self.count = len(items)
        self.msgs = [mav.mission_item_int_encode(sysid, compid, i.seq, i.frame, i.command, i.current,
                                                 i.autocontinue, i.param1, i.param2, i.param3, i.param4,
                                                 i.x, i.y, i.z, mission_type) for i in items]
        self.count_msg = mav.mission_count_encode(sysid, compid, self.count, mission_type)
        self.max_requested = -1
        self.last_sent = -1
        self.float_requests = 0
        self.ack_lost = False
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
        if mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and self._for_us(msg):
            self._on_request(msg, mtype)
        elif mtype == "MISSION_ACK" and self._for_us(msg):
            self.heard = True
            self._on_ack(msg)

    def _on_request(self, msg: Any, mtype: str) -> None:
        """The autopilot asks for an item: send it (a new one moves the upload on)."""
        seq = msg.seq
        self.heard = True
        if not 0 <= seq < self.count:
            log.debug("system %d asked for item %d of %d; ignored", self.sysid, seq, self.count)
            return
        if mtype == "MISSION_REQUEST":
            self.float_requests += 1
        new = seq > self.max_requested
        if new:
            self.max_requested = seq
            self._advance()
            self.expect = f"MISSION_REQUEST {seq + 1}" if seq + 1 < self.count else "MISSION_ACK"
        else:
            self._probe_t = None  # asked again: the next answer may be to either copy
        self.link.send(self.msgs[seq])
        self.last_sent = seq
        if new:
            self._sent()
            if self.progress_cb:
                self.progress_cb("upload", seq + 1, self.count)

    def _on_ack(self, msg: Any) -> None:
        """The autopilot's MISSION_ACK: the end of the upload, or (INVALID_SEQUENCE) a cue to move on."""
        if msg.type == MAV_MISSION_INVALID_SEQUENCE:
            # ArduPilot's answer to an item it did not ask for: not the end of the
            # transfer. After a resend of item k it means k arrived and the request for
            # k + 1 was lost: send k + 1 unasked (ArduPilot takes the item it expects).
            log.debug("system %d: MAV_MISSION_INVALID_SEQUENCE after item %d", self.sysid, self.last_sent)
            if 0 <= self.last_sent == self.max_requested and self.last_sent + 1 < self.count:
                self.last_sent += 1
                # sent as if asked for: its MISSION_ACK (if it was the last) ends the upload, and
                # a further INVALID_SEQUENCE to its resend moves on again
                self.max_requested = self.last_sent
                self._advance()
                self.link.send(self.msgs[self.last_sent])
                self._sent()
                self.expect = (f"MISSION_REQUEST {self.last_sent + 1}" if self.last_sent + 1 < self.count
                               else "MISSION_ACK")
        elif msg.type == MAV_MISSION_ERROR and self.max_requested == self.count - 1 and self.resends:
            # ArduPilot answers an item sent outside an upload with MAV_MISSION_ERROR: our
            # resend of the last item came after the vehicle had finished, so its final ACK
            # was lost. Whether the mission arrived is for the read-back to tell.
            log.debug("system %d: MAV_MISSION_ERROR to a resent last item: final ACK lost", self.sysid)
            self.ack_lost = True
            self._finish()
        elif msg.type == MAV_MISSION_ACCEPTED:
            if self.max_requested == self.count - 1:
                self._finish()
            else:  # a stale ACK (a retry of an earlier exchange): not ours
                log.debug("system %d: MISSION_ACK accepted after %d of %d items; ignored",
                          self.sysid, self.max_requested + 1, self.count)
        else:
            where = (f"on item {self.max_requested}" if self.max_requested >= 0
                     else "on MISSION_COUNT")
            self._finish(enum_name("MAV_MISSION_RESULT", msg.type), where)


class Download(Exchange):
    """MISSION_REQUEST_LIST, then the items: up to ``window`` requests outstanding at once (the
    autopilot's ``read_window``; 1 asks for each item after the last arrived). A timeout asks again
    for every item outstanding."""

    step = "download"

    def __init__(self, link: MavLink, sysid: int, compid: int, progress: Progress | None,
                 mission_type: int = 0, window: int = 1) -> None:
        super().__init__(link, sysid, compid, progress, mission_type)
        self.count = -1
        self.window = max(1, int(window))
        self.got: dict[int, RawItem] = {}
        self._asked: dict[int, float | None] = {}  # outstanding seq -> when asked (None: asked again)
        self._next = 0  # the next seq not yet asked for
        self.expect = "MISSION_COUNT"
        self.list_msg = link.mav.mission_request_list_encode(sysid, compid, mission_type)

    @property
    def items(self) -> list[RawItem]:
        return [self.got[k] for k in sorted(self.got)]

    def start(self) -> None:
        self.link.send(self.list_msg)

    def _request(self, seq: int) -> None:
        self.link.send(self.link.mav.mission_request_int_encode(self.sysid, self.compid, seq, self.mission_type))

    def _fill(self) -> None:
        """Ask for the next items until ``window`` are outstanding."""
        while self._next < self.count and len(self._asked) < self.window:
            self._request(self._next)
            self._asked[self._next] = time.monotonic()
            self._next += 1
        if self._asked:
            self.expect = f"MISSION_ITEM_INT {min(self._asked)}"

    def resend(self) -> None:
        if self.count < 0:
            self.link.send(self.list_msg)
            return
        for seq in sorted(self._asked):
            self._request(seq)
            self._asked[seq] = None

    def _complete(self) -> None:
        self.link.send(self.link.mav.mission_ack_encode(self.sysid, self.compid, MAV_MISSION_ACCEPTED,
                                                        self.mission_type))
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
            self._fill()
        elif mtype in ("MISSION_ITEM_INT", "MISSION_ITEM") and self._for_us(msg):
            self.heard = True
            if msg.seq not in self._asked:
                return  # a duplicate (or not asked for)
            asked_t = self._asked.pop(msg.seq)
            if mtype == "MISSION_ITEM" and is_global(msg.frame):
                x, y = deg_to_e7(msg.x), deg_to_e7(msg.y)
            else:
                x, y = int(msg.x), int(msg.y)
            self.got[msg.seq] = RawItem(msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue,
                                        msg.param1, msg.param2, msg.param3, msg.param4, x, y, msg.z, 0)
            self._probe_t = asked_t  # the answer to this request (None when it was asked again)
            self._advance()
            if self.progress_cb:
                self.progress_cb("download", len(self.got), self.count)
            if len(self.got) == self.count:
                self._complete()
            else:
                self._fill()
        elif mtype == "MISSION_ACK" and self._for_us(msg) and msg.type != MAV_MISSION_ACCEPTED:
            self.heard = True
            if msg.type == MAV_MISSION_ERROR:
                # ArduPilot's answer to an item that came after its upload had ended (a resend on a slow
                # link), still on its way: a download asks for nothing that earns it
                log.debug("system %d: MAV_MISSION_ERROR during a download: a late answer to an upload; ignored",
                          self.sysid)
                return
            self._finish(enum_name("MAV_MISSION_RESULT", msg.type))


class Clear(Exchange):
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
                         else enum_name("MAV_MISSION_RESULT", msg.type))


class Command(Exchange):
    def __init__(self, link: MavLink, sysid: int, compid: int, step: str, command: int,
                 params: tuple[float, ...]) -> None:
        super().__init__(link, sysid, compid, None)
        self.step = step
        self.command = command
        self.params = tuple(params) + (0.0,) * (7 - len(params))
        self.confirmation = 0
        self.expect = f"COMMAND_ACK for {enum_name('MAV_CMD', command)}"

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
            self._finish(enum_name("MAV_RESULT", msg.result))
