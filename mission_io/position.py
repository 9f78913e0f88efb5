"""Where a vehicle stands, as it reports it, and whether that is near enough its plan's start.

:func:`read_fix` asks the vehicle for its position messages (``GPS_RAW_INT``, the GNSS fix;
``GLOBAL_POSITION_INT``, the estimator's position; ArduPilot's ``EKF_STATUS_REPORT``) and
waits for them. A position is *valid* when the fix is 3D or better (fix type >= 3) and, where
the flavour reports it (ArduPilot), the EKF has an absolute horizontal position and is not in
constant-position mode. PX4 sends no EKF_STATUS_REPORT; its fix type alone decides.

The start tolerance (:func:`start_tolerance_m`) is the rule a rover must meet before it is
sent off: ``max(2 x waypoint radius, GPS error)``. Two waypoint radii: the autopilot takes the
start as reached within one radius, and a rover that stands within two drives at most one
radius off the first leg. The GPS error is twice the receiver's own horizontal accuracy
(``h_acc``, about a 95 % bound) where it reports one, else the HDOP times 2.5 m (a typical
single-frequency receiver's range error): closer than that, the reported position cannot
tell a rover at its start from one beside it. A user's ``override_m`` replaces the rule.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass

from mission_io.autopilot import autopilot_for
from mission_io.errors import MissionInputError, MissionIOError
from mission_io.flavour import flavour_or_default
from mission_io.link import MavLink
from mission_io.streams import MSG_GLOBAL_POSITION_INT, request_rates

__all__ = ["Fix", "read_fix", "start_tolerance_m", "gps_error_m", "StartRefusedError",
           "MSG_GPS_RAW_INT", "MSG_EKF_STATUS_REPORT"]

log = logging.getLogger(__name__)

MSG_GPS_RAW_INT = 24
MSG_EKF_STATUS_REPORT = 193
FIX_3D = 3
EKF_POS_HORIZ_ABS = 16
EKF_CONST_POS_MODE = 128
EKF_GRACE_S = 1.5
"""How long the EKF report is waited for once the position is in (ArduPilot streams it at 1 Hz)."""
UERE_M = 2.5
"""Metres of range error per unit of HDOP when the receiver reports no accuracy of its own."""
FIX_NAMES = {0: "no GPS", 1: "no fix", 2: "2D fix", 3: "3D fix", 4: "DGPS", 5: "RTK float", 6: "RTK fixed"}


class StartRefusedError(MissionIOError, ValueError):
    """The vehicle may not be sent off from where it stands (too far from its start, no valid
    position, outside the map or on an obstacle); one line naming it. Nothing was changed."""


@dataclass(frozen=True)
class Fix:
    """One vehicle's reported position and how far to trust it."""

    lat_deg: float
    lon_deg: float
    fix_type: int
    hdop: float | None
    """GPS_RAW_INT ``eph`` / 100 (None: unknown, 65535)."""
    h_acc_m: float | None
    """GPS_RAW_INT ``h_acc`` in metres (None: not reported)."""
    ekf_ok: bool | None
    """ArduPilot's EKF_STATUS_REPORT: absolute horizontal position, not constant-position mode
    (None: the vehicle sends none, as PX4)."""

    @property
    def valid(self) -> bool:
        return self.fix_type >= FIX_3D and self.ekf_ok is not False

    def why_invalid(self) -> str:
        if self.fix_type < FIX_3D:
            return f"GPS {FIX_NAMES.get(self.fix_type, f'fix type {self.fix_type}')} (fix type {self.fix_type}; 3 or more needed)"
        if self.ekf_ok is False:
            return "the EKF has no absolute position yet (EKF_STATUS_REPORT)"
        return ""


def gps_error_m(fix: Fix) -> float:
    """How far off the reported position may be (the module's rule); 0 when nothing is reported."""
    if fix.h_acc_m is not None and fix.h_acc_m > 0:
        return 2.0 * fix.h_acc_m
    if fix.hdop is not None:
        return UERE_M * fix.hdop
    return 0.0


def start_tolerance_m(waypoint_radius_m: float, fix: Fix, override_m: float | None = None) -> float:
    """``max(2 x waypoint_radius_m, gps_error_m(fix))``, or ``override_m`` when given."""
    if override_m is not None:
        if not (math.isfinite(override_m) and override_m > 0):
            raise MissionInputError(f"start tolerance {override_m!r} m must be a finite number > 0")
        return float(override_m)
    return max(2.0 * float(waypoint_radius_m), gps_error_m(fix))


def read_fix(link: MavLink, sysid: int, *, flavour: str | None, timeout_s: float = 3.0,
             vehicle: str | None = None) -> Fix:
    """The vehicle's position, fix and (ArduPilot) EKF state: asks for the messages at 4 Hz and
    waits for one of each. Raises :class:`StartRefusedError` when no position comes in time."""
    got: dict[str, object] = {}
    cond = threading.Condition()
    want_ekf = autopilot_for(flavour_or_default(flavour)).reports_ekf
    wanted = {"GPS_RAW_INT", "GLOBAL_POSITION_INT"} | ({"EKF_STATUS_REPORT"} if want_ekf else set())

    def on_msg(msg) -> None:
        kind = msg.get_type()
        if kind in wanted:
            with cond:
                got[kind] = msg
                cond.notify_all()

    handle = link.subscribe(sysid, on_msg)
    try:
        rates = {MSG_GPS_RAW_INT: 4.0, MSG_GLOBAL_POSITION_INT: 4.0}
        if want_ekf:
            rates[MSG_EKF_STATUS_REPORT] = 4.0
        request_rates(link, sysid, rates)
        deadline = time.monotonic() + timeout_s
        core = {"GPS_RAW_INT", "GLOBAL_POSITION_INT"}
        with cond:
            while not wanted <= set(got) and time.monotonic() < deadline:
                if core <= set(got):  # the EKF's report, if it comes at all, within about a second more
                    deadline = min(deadline, time.monotonic() + EKF_GRACE_S)
                    core = set()
                cond.wait(min(0.25, max(0.0, deadline - time.monotonic())))
            snapshot = dict(got)
    finally:
        link.unsubscribe(handle)
    who = vehicle or f"system {sysid}"
    gps, pos = snapshot.get("GPS_RAW_INT"), snapshot.get("GLOBAL_POSITION_INT")
    if gps is None and pos is None:
        raise StartRefusedError(f"{who}: no position reported within {timeout_s:g} s (no GPS_RAW_INT or "
                                "GLOBAL_POSITION_INT): its start cannot be checked")
    ekf = snapshot.get("EKF_STATUS_REPORT")
    ekf_ok = None if ekf is None else bool(ekf.flags & EKF_POS_HORIZ_ABS) and not ekf.flags & EKF_CONST_POS_MODE
    src = pos if pos is not None else gps
    h_acc = getattr(gps, "h_acc", 0) if gps is not None else 0
    return Fix(lat_deg=src.lat * 1e-7, lon_deg=src.lon * 1e-7,
               fix_type=int(gps.fix_type) if gps is not None else 0,
               hdop=(gps.eph / 100.0 if gps is not None and gps.eph != 65535 else None),
               h_acc_m=(h_acc / 1000.0 if h_acc else None), ekf_ok=ekf_ok)
