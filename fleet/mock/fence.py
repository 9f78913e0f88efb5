"""The vehicle side of fence and rally uploads, and the fence check, as ArduPilot Rover does them.

Modelled on ArduPilot's ``MissionItemProtocol_Fence`` / ``_Rally`` (GCS_MAVLink) and
``Rover::fence_check`` (Rover/fence.cpp):

* an upload of ``MAV_MISSION_TYPE_FENCE`` (1) or ``_RALLY`` (2) is staged and stored when its
  last item arrives (the fence all at once, as ``write_fence``); a fence item must be a polygon
  vertex (5001/5002, ``param1`` the vertex count, the same on each vertex of a polygon) or a
  circle (5003/5004, ``param1`` the radius > 0) in a global frame; a rally point 5100 in
  ``MAV_FRAME_GLOBAL_RELATIVE_ALT(_INT)``; anything else is refused with the MAV_MISSION_RESULT
  ArduPilot gives. Read back: fence items in ``MAV_FRAME_GLOBAL`` with z 0, rally points in
  ``MAV_FRAME_GLOBAL_RELATIVE_ALT`` with whole metres.
* the check (10 Hz on the rover): with FENCE_ENABLE 1, FENCE_TYPE bit 4 (polygon) and the rover
  armed, a position inside an exclusion zone or outside an inclusion zone is a breach; a *new*
  breach takes FENCE_ACTION once (0 report only, 1 RTL or else hold, 2 hold, 3 SmartRTL or RTL
  or hold, 4 SmartRTL or hold, 5 disarm, 6 loiter or hold). RTL drives to the closest rally
  point or home (``calc_best_rally_or_home_location``).
* avoidance (``AC_Avoid``, AVOID_ENABLE bit 1 "fence", Rover's default 3): in the modes that
  drive themselves the rover does not move closer to a fence than FENCE_MARGIN (default 2 m):
  on SITL a rover sent through an exclusion zone in AUTO stops about FENCE_MARGIN short of it and
  stays in AUTO; with AVOID_ENABLE 0 it drives on, breaches, and FENCE_ACTION acts. The mock
  stops it at the margin (SITL slows down first).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Callable

from fleet.mock import items as it
from fleet.mock.geo import offset_ne_m

log = logging.getLogger(__name__)

MISSION_TYPE_FENCE, MISSION_TYPE_RALLY = 1, 2
POLY_INCL, POLY_EXCL, CIRCLE_INCL, CIRCLE_EXCL, RALLY = 5001, 5002, 5003, 5004, 5100
_GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}
_RALLY_FRAMES = {3, 6}
FENCE_TYPE_POLYGON = 4
_UPLOAD_TIMEOUT_S, _RE_REQUEST_S = 8.0, 1.0
SEVERITY_WARNING, SEVERITY_INFO = 4, 6


@dataclass(frozen=True)
class FencePoint:
    command: int
    param1: float
    lat_e7: int
    lon_e7: int
    alt_m: int = 0


class FenceServer:
    """Stores one rover's fence and rally points and answers their upload and download."""

    def __init__(self, mav, send: Callable, text: Callable[[int, str], None]) -> None:
        self._mav = mav
        self._send = send
        self._text = text
        self.stored: dict[int, list[FencePoint]] = {MISSION_TYPE_FENCE: [], MISSION_TYPE_RALLY: []}
        self._rx_type: int | None = None
        self._rx: list[FencePoint] = []
        self._rx_count = 0
        self._dest = (0, 0)
        self._last_rx_s = self._last_req_s = 0.0

    @property
    def fence(self) -> list[FencePoint]:
        return self.stored[MISSION_TYPE_FENCE]

    @property
    def rally(self) -> list[FencePoint]:
        return self.stored[MISSION_TYPE_RALLY]

    def _ack(self, dest, result: int, mission_type: int) -> None:
        self._send(self._mav.mission_ack_encode(dest[0], dest[1], result, mission_type))

    def _request(self, now_s: float) -> None:
        self._last_req_s = now_s
        self._send(self._mav.mission_request_int_encode(self._dest[0], self._dest[1], len(self._rx), self._rx_type))

    def handle_count(self, msg, now_s: float) -> None:
        src, mtype = (msg.get_srcSystem(), msg.get_srcComponent()), msg.mission_type
        if self._rx_type is not None and src != self._dest:
            self._ack(src, it.MISSION_DENIED, mtype)
            return
        self._rx_type, self._rx, self._rx_count, self._dest = mtype, [], msg.count, src
        self._last_rx_s = now_s
        if msg.count == 0:
            self._commit()
            return
        self._request(now_s)

    def handle_item(self, msg, now_s: float) -> None:
        src, mtype = (msg.get_srcSystem(), msg.get_srcComponent()), msg.mission_type
        if self._rx_type != mtype or src != self._dest:
            self._ack(src, it.MISSION_ERROR, mtype)
            return
        if msg.seq != len(self._rx):
            self._ack(src, it.MISSION_INVALID_SEQUENCE, mtype)
            return
        as_int = msg.get_type() == "MISSION_ITEM_INT"
        lat, lon = (msg.x, msg.y) if as_int else (round(msg.x * 1e7), round(msg.y * 1e7))
        result = _check_item(mtype, msg)
        if result != it.MISSION_ACCEPTED:
            self._ack(src, result, mtype)
            self._rx_type = None
            return
        self._rx.append(FencePoint(msg.command, float(msg.param1), int(lat), int(lon),
                                   int(round(msg.z)) if mtype == MISSION_TYPE_RALLY else 0))
        self._last_rx_s = now_s
        if len(self._rx) == self._rx_count:
            self._commit()
        else:
            self._request(now_s)

    def _commit(self) -> None:
        mtype = self._rx_type
        if mtype == MISSION_TYPE_FENCE and not _polygons_whole(self._rx):
            self._ack(self._dest, it.MISSION_ERROR, mtype)
            self._rx_type = None
            return
        self.stored[mtype] = list(self._rx)
        self._rx_type = None
        self._ack(self._dest, it.MISSION_ACCEPTED, mtype)
        if mtype == MISSION_TYPE_RALLY:
            self._text(SEVERITY_INFO, "Rally points received")
        elif self._rx:
            self._text(SEVERITY_INFO, "Fence Indexed OK")    # AC_PolyFence_loader, as SITL says it
        log.info("stored %d %s item(s)", len(self.stored[mtype]), "fence" if mtype == 1 else "rally")

    def update(self, now_s: float) -> float | None:
        """Re-request a stalled item, cancel a stalled upload; when to be called next."""
        if self._rx_type is None:
            return None
        if now_s - self._last_rx_s > _UPLOAD_TIMEOUT_S:
            self._ack(self._dest, it.MISSION_OPERATION_CANCELLED, self._rx_type)
            self._text(SEVERITY_WARNING, "Fence upload timeout" if self._rx_type == 1 else "Rally upload timeout")
            self._rx_type = None
            return None
        if now_s - self._last_req_s > _RE_REQUEST_S:
            self._request(now_s)
        return self._last_req_s + _RE_REQUEST_S + 0.01

    def handle_request_list(self, msg) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        self._send(self._mav.mission_count_encode(src[0], src[1], len(self.stored[msg.mission_type]),
                                                  msg.mission_type))

    def handle_request(self, msg) -> None:
        src, mtype = (msg.get_srcSystem(), msg.get_srcComponent()), msg.mission_type
        points = self.stored[mtype]
        if msg.seq >= len(points):
            self._ack(src, it.MISSION_INVALID_SEQUENCE, mtype)
            return
        p = points[msg.seq]
        frame = 3 if mtype == MISSION_TYPE_RALLY else 0
        if msg.get_type() == "MISSION_REQUEST_INT":
            out = self._mav.mission_item_int_encode(src[0], src[1], msg.seq, frame, p.command, 0, 0, p.param1, 0, 0,
                                                    0, p.lat_e7, p.lon_e7, float(p.alt_m), mtype)
        else:
            out = self._mav.mission_item_encode(src[0], src[1], msg.seq, frame, p.command, 0, 0, p.param1, 0, 0, 0,
                                                p.lat_e7 * 1e-7, p.lon_e7 * 1e-7, float(p.alt_m), mtype)
        self._send(out)

    def handle_clear_all(self, msg) -> None:
        mtype = msg.mission_type
        for t in ((MISSION_TYPE_FENCE, MISSION_TYPE_RALLY) if mtype == 255 else (mtype,)):
            self.stored[t] = []
        if mtype != 255:
            self._ack((msg.get_srcSystem(), msg.get_srcComponent()), it.MISSION_ACCEPTED, mtype)


def _check_item(mtype: int, msg) -> int:
    if mtype == MISSION_TYPE_RALLY:
        if msg.command != RALLY:
            return it.MISSION_UNSUPPORTED
        return it.MISSION_ACCEPTED if msg.frame in _RALLY_FRAMES else it.MISSION_UNSUPPORTED_FRAME
    if msg.frame not in _GLOBAL_FRAMES:
        return it.MISSION_UNSUPPORTED_FRAME
    if msg.command in (POLY_INCL, POLY_EXCL):
        return it.MISSION_ACCEPTED if 3 <= msg.param1 <= 255 else it.MISSION_INVALID_PARAM1
    if msg.command in (CIRCLE_INCL, CIRCLE_EXCL):
        return it.MISSION_ACCEPTED if msg.param1 > 0 else it.MISSION_INVALID_PARAM1
    return it.MISSION_UNSUPPORTED


def _polygons_whole(points: list[FencePoint]) -> bool:
    """Each polygon's vertices follow each other, as many as each says (AC_PolyFence_loader's check)."""
    k = 0
    while k < len(points):
        p = points[k]
        if p.command in (CIRCLE_INCL, CIRCLE_EXCL):
            k += 1
            continue
        n = int(p.param1)
        run = points[k:k + n]
        if len(run) != n or any(q.command != p.command or int(q.param1) != n for q in run):
            return False
        k += n
    return True


def _zones(points: list[FencePoint]):
    """(inclusion?, circle (lat, lon, r) or polygon [(lat, lon), ...]) per zone."""
    k = 0
    while k < len(points):
        p = points[k]
        if p.command in (CIRCLE_INCL, CIRCLE_EXCL):
            yield p.command == CIRCLE_INCL, (p.lat_e7, p.lon_e7, p.param1)
            k += 1
        else:
            n = int(p.param1)
            yield p.command == POLY_INCL, [(q.lat_e7, q.lon_e7) for q in points[k:k + n]]
            k += n


def _inside(lat_e7: float, lon_e7: float, zone) -> bool:
    if isinstance(zone, tuple):
        n, e = offset_ne_m(zone[0], zone[1], lat_e7, lon_e7)
        return (n * n + e * e) ** 0.5 < zone[2]
    pts = [offset_ne_m(lat_e7, lon_e7, a, b) for a, b in zone]   # vertices relative to the rover
    inside = False
    for (n0, e0), (n1, e1) in zip(pts, pts[1:] + pts[:1]):
        if (n0 > 0) != (n1 > 0) and 0 < e0 + (0 - n0) * (e1 - e0) / (n1 - n0):
            inside = not inside
    return inside


def _boundary_m(lat_e7: float, lon_e7: float, zone) -> float:
    """Distance from the point to the zone's boundary, metres."""
    if isinstance(zone, tuple):
        n, e = offset_ne_m(zone[0], zone[1], lat_e7, lon_e7)
        return abs((n * n + e * e) ** 0.5 - zone[2])
    pts = [offset_ne_m(lat_e7, lon_e7, a, b) for a, b in zone]
    best = float("inf")
    for (n0, e0), (n1, e1) in zip(pts, pts[1:] + pts[:1]):
        dn, de = n1 - n0, e1 - e0
        t = min(max(-(n0 * dn + e0 * de) / (dn * dn + de * de), 0.0), 1.0)
        best = min(best, ((n0 + t * dn) ** 2 + (e0 + t * de) ** 2) ** 0.5)
    return best


def clearance_m(points: list[FencePoint], lat_e7: float, lon_e7: float) -> float:
    """How far the point is from the nearest fence, metres; negative when it is breached."""
    best = float("inf")
    for inclusion, zone in _zones(points):
        d = _boundary_m(lat_e7, lon_e7, zone)
        best = min(best, d if _inside(lat_e7, lon_e7, zone) == inclusion else -d)
    return best


def breached(points: list[FencePoint], lat_e7: float, lon_e7: float) -> bool:
    """Inside an exclusion zone or outside an inclusion zone."""
    for inclusion, zone in _zones(points):
        if _inside(lat_e7, lon_e7, zone) != inclusion:
            return True
    return False


def closest_rally_or_home(rally: list[FencePoint], lat_e7: float, lon_e7: float,
                          home: tuple[float, float]) -> tuple[float, float]:
    """Where Rover's RTL drives: the closest rally point, or home when it is closer."""
    def dist(p):
        n, e = offset_ne_m(lat_e7, lon_e7, p[0], p[1])
        return n * n + e * e
    return min([(float(p.lat_e7), float(p.lon_e7)) for p in rally] + [home], key=dist)
