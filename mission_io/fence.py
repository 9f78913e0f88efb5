"""The autopilot's fence and rally points: keep-out zones as ``MAV_MISSION_TYPE_FENCE``, the
rover's start as ``MAV_MISSION_TYPE_RALLY``, and the FENCE_* parameters that arm them.

Encoding (as ArduPilot's ``MissionItemProtocol_Fence`` stores and reads them back): each polygon
vertex is one item, ``MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION`` (5001) or ``..._EXCLUSION``
(5002), frame ``MAV_FRAME_GLOBAL``, ``param1`` the polygon's vertex count, ``x``/``y`` the vertex;
a circle is one item (5003 inclusion / 5004 exclusion), ``param1`` its radius in metres. A rally
point is ``MAV_CMD_NAV_RALLY_POINT`` (5100) in ``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT``, altitude in
whole metres. ArduPilot reads fence items back with z 0 and frame ``MAV_FRAME_GLOBAL``, rally
points with ``MAV_FRAME_GLOBAL_RELATIVE_ALT``: the comparison is modulo INT-ness.

Parameters: each flavour's own (:meth:`mission_io.autopilot.Autopilot.fence_params`). ArduPilot
Rover 4.x: FENCE_ENABLE 1, FENCE_TYPE 4 (polygon: its polygon fence holds the circle items too),
FENCE_ACTION (Rover's failsafe action: 0 report only, 1 RTL, 2 hold). PX4: GF_ACTION (1 warning,
2 hold mode, 3 return mode; it has no enable parameter, a stored fence acts). Each is read back; the
fence is kept from acting while it goes up (ArduPilot FENCE_ENABLE 0, PX4 GF_ACTION 0) and armed
last, after both uploads were read back.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from enum import Enum

from mission_io.errors import MissionError, MissionState
from mission_io.exchanges import Upload
from mission_io.geodesy import GeoFrame
from mission_io.items import MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, RawItem, deg_to_e7
from mission_io.link import MavLink
from mission_io.paramchange import ParamChange
from mission_io.paramvalue import same_value
from mission_io.autopilot.base import FenceBreach
from mission_io.protocol import _autopilot, _compid, _download, _timeout_error
from mtusp.zones import KeepOut, ZoneKind

__all__ = ["MISSION_TYPE_FENCE", "MISSION_TYPE_RALLY", "FenceAction", "FenceResult", "fence_items",
           "rally_items", "upload_items", "download_items", "compare_items", "apply_fence"]

log = logging.getLogger(__name__)
MISSION_TYPE_FENCE, MISSION_TYPE_RALLY = 1, 2
CMD_POLY_INCLUSION, CMD_POLY_EXCLUSION = 5001, 5002
CMD_CIRCLE_INCLUSION, CMD_CIRCLE_EXCLUSION = 5003, 5004
CMD_RALLY_POINT = 5100
_TYPE_NAME = {MISSION_TYPE_FENCE: "fence", MISSION_TYPE_RALLY: "rally"}


class FenceAction(str, Enum):
    """What the autopilot does on a breach (``--fence``); ``off`` leaves fence and rally alone."""

    OFF = "off"
    REPORT = "report"
    RTL = "rtl"
    HOLD = "hold"

    @property
    def breach(self) -> FenceBreach:
        """The autopilots' breach action (``off`` has none: ValueError)."""
        return FenceBreach(self.value)


_ACTION_WORDS = {FenceBreach.REPORT: "report", FenceBreach.RTL: "RTL", FenceBreach.HOLD: "hold"}


@dataclass(frozen=True)
class FenceResult:
    vehicle: str
    fence_items: int
    rally_items: int
    params: dict[str, float]
    """The parameters set, in order (the last armed the fence), as the vehicle echoed them."""
    duration_ns: int
    action: FenceBreach = FenceBreach.HOLD
    action_param: str = "FENCE_ACTION"
    """The flavour's breach-action parameter (:attr:`mission_io.autopilot.Autopilot.fence_action_param`)."""
    changes: tuple[ParamChange, ...] = ()
    """Each parameter that ended with another value than it had before (for the parameter record,
    :mod:`mission_io.paramrecord`, so that ``mtusp params restore`` puts it back)."""

    def summary(self) -> str:
        arm = list(self.params)[-1] if self.params else self.action_param
        armed = "" if arm == self.action_param else f"{arm} {self.params[arm]:g}, "
        return (f"{self.vehicle}: fence of {self.fence_items} items and {self.rally_items} rally point(s) "
                f"uploaded and verified, {armed}{self.action_param} {_ACTION_WORDS[self.action]} "
                f"({self.duration_ns / 1e6:.0f} ms)")


def fence_items(keep_out: KeepOut, frame: GeoFrame) -> tuple[RawItem, ...]:
    """The fence items of ``keep_out`` (map metres, placed on the Earth by ``frame``)."""
    items: list[RawItem] = []
    for zone in keep_out.zones:
        inclusion = zone.kind is ZoneKind.INCLUSION
        if zone.is_circle:
            lat, lon, _ = frame.to_wgs84(*zone.centre_m)
            cmd = CMD_CIRCLE_INCLUSION if inclusion else CMD_CIRCLE_EXCLUSION
            items.append(RawItem(len(items), MAV_FRAME_GLOBAL, cmd, 0, 1, zone.radius_m,
                                 x=deg_to_e7(lat), y=deg_to_e7(lon), mission_type=MISSION_TYPE_FENCE))
            continue
        cmd = CMD_POLY_INCLUSION if inclusion else CMD_POLY_EXCLUSION
        for x, y in zone.polygon_m:
            lat, lon, _ = frame.to_wgs84(x, y)
            items.append(RawItem(len(items), MAV_FRAME_GLOBAL, cmd, 0, 1, float(len(zone.polygon_m)),
                                 x=deg_to_e7(lat), y=deg_to_e7(lon), mission_type=MISSION_TYPE_FENCE))
    return tuple(items)


def rally_items(points_m: list[tuple[float, float]], frame: GeoFrame) -> tuple[RawItem, ...]:
    """One rally point per map-frame point, at 0 m relative altitude."""
    out = []
    for k, (x, y) in enumerate(points_m):
        lat, lon, _ = frame.to_wgs84(x, y)
        out.append(RawItem(k, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, CMD_RALLY_POINT, 0, 1,
                           x=deg_to_e7(lat), y=deg_to_e7(lon), z=0.0, mission_type=MISSION_TYPE_RALLY))
    return tuple(out)


def compare_items(ours: tuple[RawItem, ...], theirs: list[RawItem]) -> str:
    """'' when the vehicle holds our fence or rally items, else what differs first."""
    if len(theirs) != len(ours):
        return f"vehicle has {len(theirs)} items, we uploaded {len(ours)}"
    for a, b in zip(ours, theirs):
        diff = a.differences(b, ignore=("current", "autocontinue", "mission_type"))
        if diff:
            return f"item {a.seq}: " + ", ".join(diff)
    return ""


def download_items(link: MavLink, sysid: int, mission_type: int, *, vehicle: str, timeout_s: float = 1.0,
                   retries: int = 5, heartbeat_timeout_s: float = 3.0) -> list[RawItem]:
    """The fence (1) or rally (2) items system ``sysid`` holds."""
    with link.target_lock(sysid):
        compid = link.wait_heartbeat(sysid, heartbeat_timeout_s).compid
        return _download(link, sysid, compid, vehicle, f"{_TYPE_NAME[mission_type]} download", timeout_s, retries,
                         None, mission_type=mission_type)


def upload_items(link: MavLink, sysid: int, items: tuple[RawItem, ...], mission_type: int, *, vehicle: str,
                 timeout_s: float = 1.0, retries: int = 5, heartbeat_timeout_s: float = 3.0) -> None:
    """Upload fence or rally items (an empty tuple clears them), read them back and compare."""
    name = _TYPE_NAME[mission_type]
    with link.target_lock(sysid):
        compid = link.wait_heartbeat(sysid, heartbeat_timeout_s).compid
        ex = Upload(link, sysid, compid, items, None, mission_type)
        if not ex.run(timeout_s, retries) and not (ex.max_requested == ex.count - 1):
            raise _timeout_error(ex, vehicle, f"{name} upload", timeout_s, retries, MissionState.UNKNOWN)
        if ex.error is not None:
            raise MissionError(vehicle, f"{name} upload", ex.error, detail=ex.detail, mission_state=MissionState.UNKNOWN)
    got = download_items(link, sysid, mission_type, vehicle=vehicle, timeout_s=timeout_s, retries=retries,
                         heartbeat_timeout_s=heartbeat_timeout_s)
    problem = compare_items(items, got)
    if problem:
        raise MissionError(vehicle, f"{name} verify", "read-back differs", detail=problem, mission_state=MissionState.UNKNOWN)


def apply_fence(link: MavLink, sysid: int, keep_out: KeepOut, rally_m: list[tuple[float, float]],
                frame: GeoFrame, action: FenceAction, *, vehicle: str, timeout_s: float = 1.0, retries: int = 5,
                heartbeat_timeout_s: float = 3.0, flavour: str | None = None) -> FenceResult:
    """Fence (from ``keep_out``) and rally points up, read back, then the flavour's fence parameters
    set and read back (``flavour`` None: the one the vehicle's heartbeat names).

    The fence is kept from acting (:meth:`~mission_io.autopilot.Autopilot.fence_off`) while the new
    one goes up, so that a half-written fence never acts; it is armed once everything is verified.
    """
    from mission_io.params import VehicleParams

    t0 = time.monotonic_ns()
    _compid(link, sysid, vehicle, "fence", heartbeat_timeout_s)
    autopilot = _autopilot(link, sysid, flavour)
    params = VehicleParams(link, sysid, vehicle=vehicle, timeout_s=min(timeout_s, 0.5), retries=min(retries, 3),
                           heartbeat_timeout_s=heartbeat_timeout_s)
    fence = fence_items(keep_out, frame)
    rally = rally_items(rally_m, frame)
    kw = {"vehicle": vehicle, "timeout_s": timeout_s, "retries": retries, "heartbeat_timeout_s": heartbeat_timeout_s}
    off, wanted = autopilot.fence_off(), autopilot.fence_params(action.breach)
    before = params.read_many(list(dict.fromkeys([off[0], *(name for name, _ in wanted)])))
    params.set(*off)
    final = {off[0]: off[1]}
    upload_items(link, sysid, fence, MISSION_TYPE_FENCE, **kw)
    upload_items(link, sysid, rally, MISSION_TYPE_RALLY, **kw)
    set_to = {name: params.set(name, value).value for name, value in wanted}
    final.update(set_to)
    changes = tuple(ParamChange(name, was.value, final[name]) for name, was in before.items()
                    if not same_value(was.value, final[name], was.param_type))
    result = FenceResult(vehicle, len(fence), len(rally), set_to, time.monotonic_ns() - t0, action.breach,
                         autopilot.fence_action_param, changes)
    log.info("%s", result.summary())
    return result
