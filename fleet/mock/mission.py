"""The vehicle side of the MAVLink mission protocol.

Modelled on ArduPilot's ``MissionItemProtocol`` (GCS_MAVLink): an upload starts
with MISSION_COUNT, the vehicle requests each item in turn (ArduPilot with the
deprecated float MISSION_REQUEST, PX4 with MISSION_REQUEST_INT), re-requests an
item that does not arrive (ArduPilot after 1 s, PX4 after 0.25 s) and cancels an
upload that stalls (ArduPilot after 8 s, PX4 after 5 s) with MISSION_ACK
``MAV_MISSION_OPERATION_CANCELLED`` and a STATUSTEXT. Downloads are stateless:
MISSION_REQUEST_LIST is answered with MISSION_COUNT and each request with its item.
"""

from __future__ import annotations

import logging
from dataclasses import replace
from typing import Callable

from fleet.mock import items as it
from fleet.mock.personality import Personality
from fleet.mock.items import MissionItem

log = logging.getLogger(__name__)

MISSION_TYPE_MISSION = 0
MISSION_TYPE_ALL = 255
SEVERITY_WARNING = 4
SEVERITY_INFO = 6



class MissionServer:
    """Holds one vehicle's mission and answers the mission protocol for it.

    ``send(msg)`` transmits a pymavlink message built with ``mav``; ``text(severity, s)``
    sends a STATUSTEXT; ``home()`` gives (lat_e7, lon_e7, alt_m); ``current_nav()`` the
    index of the nav command being executed (None when the mission is not running);
    ``on_change()`` is called after the stored mission changed; ``ready()`` says whether the
    vehicle has its position (ArduPilot refuses uploads before, MAV_MISSION_NO_SPACE, as SITL
    does while booting); the next item is requested ``item_interval_s`` after one arrives.
    """

    def __init__(self, *, personality: Personality, max_items: int, upload_commit: str, mav, send: Callable,
                 text: Callable[[int, str], None], home: Callable[[], tuple[int, int, float]],
                 current_nav: Callable[[], int | None], on_change: Callable[[], None],
                 ready: Callable[[], bool] = lambda: True, item_interval_s: float = 0.0) -> None:
        self.personality = p = personality
        self.flavour = p.flavour
        self.max_items = max_items
        self.upload_commit = upload_commit
        self._mav = mav
        self._send = send
        self._text = text
        self._home = home
        self._current_nav = current_nav
        self._on_change = on_change
        self._ready = ready
        self.item_interval_s = item_interval_s
        self._request_due_s: float | None = None    # paced request for the next item
        self._float_warned: set[int] = set()
        self.refuse_next_upload = False
        self._store = p.store_item
        self._retry_s, self._timeout_s = p.upload_retry_s, p.upload_cancel_s
        # ArduPilot keeps home in slot 0 as soon as home is set.
        self.items: list[MissionItem] = [it.home_item(*home())] if p.home_at_seq0 else []
        self.receiving = False
        self._dest = (0, 0)
        self._request_i = 0
        self._request_last = -1
        self._staged: list[MissionItem | None] = []
        self._last_receive_s = 0.0
        self._last_request_s = 0.0
        self.uploads_completed = 0
        self.uploaded_current: int | None = None   # seq of the item uploaded with current=1
        self._staged_current: int | None = None

    # ----------------------------------------------------------------- helpers
    def _ack(self, dest: tuple[int, int], result: int, mission_type: int = MISSION_TYPE_MISSION) -> None:
        self._send(self._mav.mission_ack_encode(dest[0], dest[1], result, mission_type))

    def count(self) -> int:
        return len(self.items)

    def _send_request(self, now_s: float) -> None:
        sysid, compid = self._dest
        if self.personality.requests_items_as_int:
            msg = self._mav.mission_request_int_encode(sysid, compid, self._request_i, MISSION_TYPE_MISSION)
        else:
            msg = self._mav.mission_request_encode(sysid, compid, self._request_i, MISSION_TYPE_MISSION)
        self._last_request_s = now_s
        self._send(msg)

    def _abort_upload(self) -> None:
        self.receiving = False
        self._staged = []
        self._request_due_s = None

    # ------------------------------------------------------------------ upload
    def handle_count(self, msg, now_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type != MISSION_TYPE_MISSION:
            # No fence / rally storage: an empty one is fine, anything else is refused.
            self._ack(src, it.MISSION_ACCEPTED if msg.count == 0 else it.MISSION_UNSUPPORTED, mission_type)
            return
        if self.personality.upload_needs_position and not self._ready():
            log.info("refusing upload of %d items: not ready (no EKF position yet)", msg.count)
            self._ack(src, it.MISSION_NO_SPACE)
            return
        if self.refuse_next_upload:
            self.refuse_next_upload = False
            log.info("refusing upload of %d items (fault)", msg.count)
            self._ack(src, it.MISSION_DENIED)
            return
        if self.receiving:
            if src != self._dest:
                self._ack(src, it.MISSION_DENIED)
                return
            self._abort_upload()  # the same sender restarts its upload
        if msg.count > self.max_items:
            self._ack(src, it.MISSION_NO_SPACE)
            self._text(SEVERITY_WARNING, f"Only {self.max_items} items are supported")
            return
        if self.upload_commit == "in_place":
            del self.items[msg.count:]  # AP_Mission::truncate()
            self._on_change()
        if msg.count == 0:
            self._dest = src
            self._complete(now_s, [])
            return
        self.receiving = True
        self._dest = src
        self._request_i = 0
        self._request_last = msg.count - 1
        self._staged = [None] * msg.count
        self._staged_current = None
        self._last_receive_s = now_s
        self._send_request(now_s)

    def handle_item(self, msg, now_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if getattr(msg, "mission_type", 0) != MISSION_TYPE_MISSION:
            self._ack(src, it.MISSION_UNSUPPORTED, getattr(msg, "mission_type", 0))
            return
        if not self.receiving:
            # GCS_MAVLINK::handle_mission_item: no upload open. A client re-sending its last item
            # after a lost final ACK gets this too, on a real rover as here.
            log.warning("MISSION_ITEM seq %d from %d/%d outside an upload: MAV_MISSION_ERROR, as ArduPilot "
                        "answers (e.g. a re-sent last item after a lost final ACK; read the mission back "
                        "instead)", msg.seq, src[0], src[1])
            self._ack(src, it.MISSION_ERROR)
            return
        if msg.seq != self._request_i:
            self._ack(src, it.MISSION_INVALID_SEQUENCE)
            return
        if src != self._dest:
            self._ack(src, it.MISSION_DENIED)
            return
        item = MissionItem.from_msg(msg)
        result, stored = self._store(item)
        if result == it.MISSION_ACCEPTED and item.command == it.CMD_DO_JUMP:
            target = int(stored.param1)
            if (target >= len(self.items) and target > self._request_last) or target == 0:
                result = it.MISSION_ERROR
        if result == it.MISSION_ACCEPTED and self.upload_commit == "in_place" and msg.seq > len(self.items):
            result = it.MISSION_ERROR
        if result != it.MISSION_ACCEPTED:
            log.info("item %d (command %d, frame %d) refused: %d", msg.seq, item.command, item.frame, result)
            self._ack(src, result)
            self._abort_upload()
            return
        if self.upload_commit == "in_place":
            if msg.seq < len(self.items):
                self.items[msg.seq] = stored
            else:
                self.items.append(stored)
            self._on_change()
        self._staged[msg.seq] = stored
        if msg.current == 1 and self._staged_current is None:
            self._staged_current = msg.seq
        self._last_receive_s = now_s
        self._request_i += 1
        if self._request_i > self._request_last:
            self._complete(now_s, self._staged)
            return
        if self.item_interval_s > 0:
            self._request_due_s = now_s + self.item_interval_s   # sent from update()
        else:
            self._send_request(now_s)

    def _complete(self, now_s: float, staged: list) -> None:
        self.receiving = False
        self.uploaded_current = self._staged_current
        if self.upload_commit == "atomic":
            self.items = list(staged)
        self._staged = []
        self.uploads_completed += 1
        self._on_change()
        self._ack(self._dest, it.MISSION_ACCEPTED)
        if self.personality.upload_done_text:  # ArduPilot queues its STATUSTEXTs: they follow the ACK
            self._text(SEVERITY_INFO, self.personality.upload_done_text)

    def update(self, now_s: float) -> float | None:
        """Re-request or cancel a stalled upload; returns when to be called next (or None)."""
        if not self.receiving:
            return None
        if self._request_due_s is not None:
            if now_s + 1e-4 < self._request_due_s:
                return self._request_due_s
            self._request_due_s = None
            self._send_request(now_s)
        if now_s - self._last_receive_s > self._timeout_s:
            self._abort_upload()
            self._ack(self._dest, it.MISSION_OPERATION_CANCELLED)
            self._text(SEVERITY_WARNING, self.personality.upload_timeout_text)
            return None
        if now_s - self._last_request_s > self._retry_s:
            self._send_request(now_s)
        return min(self._last_request_s + self._retry_s, self._last_receive_s + self._timeout_s) + 0.01

    # ---------------------------------------------------------------- download
    def handle_request_list(self, msg) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type != MISSION_TYPE_MISSION:
            self._send(self._mav.mission_count_encode(src[0], src[1], 0, mission_type))
            return
        if self.receiving:
            self._ack(src, it.MISSION_DENIED)
            return
        self._send(self._mav.mission_count_encode(src[0], src[1], self.count(), MISSION_TYPE_MISSION))

    def handle_request(self, msg) -> None:
        """MISSION_REQUEST_INT (answered with MISSION_ITEM_INT) or MISSION_REQUEST (MISSION_ITEM)."""
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type != MISSION_TYPE_MISSION:
            self._ack(src, it.MISSION_ERROR, mission_type)
            return
        if self.receiving:
            self._ack(src, it.MISSION_DENIED)
            return
        seq = msg.seq
        as_int = msg.get_type() == "MISSION_REQUEST_INT"
        if self.personality.warns_float_request and not as_int and src[0] not in self._float_warned:
            self._float_warned.add(src[0])     # GCS_MAVLINK::handle_mission_request, once per sender
            self._text(SEVERITY_WARNING, "got MISSION_REQUEST; use MISSION_REQUEST_INT!")
        if self.personality.home_at_seq0:
            if seq != 0 and seq >= self.count():
                # "educate the GCS on the actual size of the mission"
                self._send(self._mav.mission_count_encode(src[0], src[1], self.count(), MISSION_TYPE_MISSION))
                self._ack(src, it.MISSION_ERROR)
                return
            item = it.home_item(*self._home()) if seq == 0 else self.items[seq]
            nav = self._current_nav()
            # ArduPilot compares the command id with the current nav index (sic).
            current = 1 if nav is not None and item.command == nav else 0
            item = replace(item, seq=seq, current=current, autocontinue=1)
        else:
            if seq >= self.count():
                self._ack(src, it.MISSION_INVALID_SEQUENCE)
                return
            item = self.items[seq]
            nav = self._current_nav()
            item = replace(item, seq=seq, current=1 if nav == seq else 0,
                           frame=it.px4_readback_frame(item.frame, as_int))
        if as_int:
            out = self._mav.mission_item_int_encode(
                src[0], src[1], item.seq, item.frame, item.command, item.current, item.autocontinue,
                item.param1, item.param2, item.param3, item.param4, item.x, item.y, item.z, MISSION_TYPE_MISSION)
        else:
            x, y = (item.x, item.y) if item.command in (202, 203) else (item.x * 1e-7, item.y * 1e-7)
            out = self._mav.mission_item_encode(
                src[0], src[1], item.seq, item.frame, item.command, item.current, item.autocontinue,
                item.param1, item.param2, item.param3, item.param4, x, y, item.z, MISSION_TYPE_MISSION)
        self._send(out)

    # ------------------------------------------------------------------- clear
    def handle_clear_all(self, msg, mission_running: bool) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = getattr(msg, "mission_type", 0)
        if mission_type not in (MISSION_TYPE_MISSION, MISSION_TYPE_ALL):
            self._ack(src, it.MISSION_ACCEPTED, mission_type)
            return
        # AP_Mission::clear() refuses while the mission runs.
        if self.receiving or (self.personality.clear_refused_while_running and mission_running):
            self._ack(src, it.MISSION_ERROR, mission_type)
            return
        self.items = []
        self._on_change()
        self._ack(src, it.MISSION_ACCEPTED, mission_type)
