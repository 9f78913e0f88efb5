"""Mission items in two layers, as MAVSDK keeps them.

* :class:`Waypoint`, the semantic layer: units in the field names, nothing MAVLink-specific.
* :class:`RawItem`, the raw layer: field for field MAVLink ``MISSION_ITEM_INT``
  (``x``/``y`` are latitude/longitude in degrees * 1e7).
* :class:`Mission`: one vehicle's mission, holding the raw items exactly as they go on the
  wire, the semantic waypoints they came from, and the planned home.

Encoding (``waypoints_to_items``): for the ArduPilot flavour seq 0 is the home
(``MAV_CMD_NAV_WAYPOINT`` in ``MAV_FRAME_GLOBAL``, absolute altitude; ArduPilot ignores
what is uploaded there); PX4 has no home item. A waypoint whose ``speed_m_s`` differs from
the speed in force is preceded by ``MAV_CMD_DO_CHANGE_SPEED`` (ground speed, throttle
unchanged). Each waypoint is ``MAV_CMD_NAV_WAYPOINT`` in ``MAV_FRAME_GLOBAL_RELATIVE_ALT_INT``
with ``param1`` = hold time (the dwell at a surveillance point, the paper's Remark 1),
acceptance and pass radius 0 (the autopilot's default) and yaw NaN (unchanged) for PX4.
ArduPilot stores only what a command uses (``AP_Mission``): its waypoints get yaw 0 and
the hold time rounded to whole seconds, which is what it reads back. A run of waypoints with
``reverse`` (a car driving backwards to them) is preceded by ``MAV_CMD_DO_SET_REVERSE`` 1 and
followed by ``MAV_CMD_DO_SET_REVERSE`` 0 (before the next forward waypoint, or at the end):
ArduPilot Rover runs the DO command once the waypoint before it is reached, and drives to the
waypoints after it backwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

from mission_io.autopilot import autopilot_for
from mission_io.errors import MissionInputError
from mission_io.flavour import DEFAULT_FLAVOUR, Flavour
from mission_io.paramvalue import f32 as _f32

__all__ = [
    "FLAVOURS", "MAV_CMD_NAV_WAYPOINT", "MAV_CMD_DO_CHANGE_SPEED", "MAV_CMD_NAV_LOITER_TIME", "MAV_CMD_DO_SET_REVERSE",
    "MAV_FRAME_GLOBAL", "MAV_FRAME_GLOBAL_RELATIVE_ALT", "MAV_FRAME_GLOBAL_RELATIVE_ALT_INT",
    "MAV_FRAME_MISSION", "Waypoint", "RawItem", "Mission", "waypoints_to_items", "items_to_waypoints",
    "deg_to_e7", "e7_to_deg", "int_frame", "float_frame", "is_global", "with_flavour",
]

FLAVOURS = tuple(Flavour)  # the names, in order (mission_io.flavour)

# MAVLink numbers (common.xml), kept here so this module needs no pymavlink import.
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_SET_REVERSE = 194
MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 11
_INT_OF = {MAV_FRAME_GLOBAL: MAV_FRAME_GLOBAL_INT,
           MAV_FRAME_GLOBAL_RELATIVE_ALT: MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
           MAV_FRAME_GLOBAL_TERRAIN_ALT: MAV_FRAME_GLOBAL_TERRAIN_ALT_INT}
_FLOAT_OF = {v: k for k, v in _INT_OF.items()}
SPEED_TYPE_GROUND = 1.0


def int_frame(frame: int) -> int:
    """The ``*_INT`` twin of a global frame (itself if it has none)."""
    return _INT_OF.get(frame, frame)


def float_frame(frame: int) -> int:
    """The non-INT twin of a global ``*_INT`` frame (itself if it has none)."""
    return _FLOAT_OF.get(frame, frame)


def is_global(frame: int) -> bool:
    return frame in _INT_OF or frame in _FLOAT_OF


def deg_to_e7(value_deg: float) -> int:
    """Degrees -> MAVLink int32 degrees * 1e7, rounded to nearest."""
    return int(round(value_deg * 1e7))


def e7_to_deg(value_e7: int) -> float:
    return value_e7 / 1e7


@dataclass(frozen=True)
class Waypoint:
    """A place to drive to, in WGS84; the semantic layer of a mission."""

    latitude_deg: float
    longitude_deg: float
    relative_altitude_m: float = 0.0
    speed_m_s: float | None = None  # None: keep the speed in force
    hold_s: float = 0.0  # dwell before going on (sensor scan at a surveillance point)
    reverse: bool = False  # driven to backwards (a car's backward stretch)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.latitude_deg) and -90.0 <= self.latitude_deg <= 90.0):
            raise MissionInputError(f"Waypoint latitude_deg={self.latitude_deg} outside [-90, 90]")
        if not (math.isfinite(self.longitude_deg) and -180.0 <= self.longitude_deg <= 180.0):
            raise MissionInputError(f"Waypoint longitude_deg={self.longitude_deg} outside [-180, 180]")
        if not math.isfinite(self.relative_altitude_m):
            raise MissionInputError(f"Waypoint relative_altitude_m={self.relative_altitude_m} not finite")
        if self.speed_m_s is not None and not (math.isfinite(self.speed_m_s) and self.speed_m_s > 0):
            raise MissionInputError(f"Waypoint speed_m_s={self.speed_m_s} must be > 0 or None")
        if not (math.isfinite(self.hold_s) and self.hold_s >= 0):
            raise MissionInputError(f"Waypoint hold_s={self.hold_s} must be >= 0")


@dataclass(frozen=True)
class RawItem:
    """Exactly MAVLink ``MISSION_ITEM_INT`` (``x``, ``y`` in degrees * 1e7 for global frames)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    mission_type: int = 0

    def __post_init__(self) -> None:
        # One NaN object for every NaN param, so that == on items (tuples compare by
        # identity first) treats NaN as equal to NaN, as a mission file or a vehicle does.
        for name in ("param1", "param2", "param3", "param4", "z"):
            value = getattr(self, name)
            if value != value and value is not math.nan:
                object.__setattr__(self, name, math.nan)

    def as_wire(self) -> "RawItem":
        """The item as a vehicle stores it: float32 params and z, ``*_INT`` frame."""
        return replace(self, frame=int_frame(self.frame), param1=_f32(self.param1),
                       param2=_f32(self.param2), param3=_f32(self.param3),
                       param4=_f32(self.param4), z=_f32(self.z))

    def same_as(self, other: "RawItem", ignore: tuple[str, ...] = ()) -> bool:
        """Equal after float32 rounding, with a frame equal to its non-INT twin, NaN == NaN."""
        return not self.differences(other, ignore)

    def differences(self, other: "RawItem", ignore: tuple[str, ...] = ()) -> list[str]:
        """The fields that differ (see :meth:`same_as`), as ``name=ours/theirs``."""
        a, b = self.as_wire(), other.as_wire()
        out = []
        for f in fields(RawItem):
            if f.name in ignore:
                continue
            va, vb = getattr(a, f.name), getattr(b, f.name)
            if isinstance(va, float) and isinstance(vb, float) and math.isnan(va) and math.isnan(vb):
                continue
            if va != vb:
                out.append(f"{f.name}={va!r}/{vb!r}")
        return out


@dataclass(frozen=True)
class Mission:
    """One vehicle's mission: the raw items as uploaded, and where they came from.

    ``items[i].seq == i`` always. ``home`` is the planned home (the start); for the
    ArduPilot flavour it is also ``items[0]``. ``waypoints`` is the semantic layer
    (without the home).
    """

    vehicle_id: str
    flavour: Flavour
    items: tuple[RawItem, ...]
    home: Waypoint | None = None
    waypoints: tuple[Waypoint, ...] = field(default=(), compare=False)
    home_alt_m: float = field(default=0.0, compare=False)  # the planned home's altitude, m AMSL

    def __post_init__(self) -> None:
        object.__setattr__(self, "flavour", Flavour(self.flavour))
        if not isinstance(self.vehicle_id, str) or not self.vehicle_id:
            raise MissionInputError(f"Mission vehicle_id={self.vehicle_id!r} must be a non-empty string")
        for i, item in enumerate(self.items):
            if item.seq != i:
                raise MissionInputError(f"Mission {self.vehicle_id}: item {i} has seq {item.seq}")
        if not self.waypoints and self.items:
            try:
                decoded = items_to_waypoints(self.items, self.flavour)
            except MissionInputError:  # e.g. a downloaded mission with items we cannot read
                decoded = ()
            object.__setattr__(self, "waypoints", decoded)

    @classmethod
    def from_waypoints(cls, vehicle_id: str, waypoints: list[Waypoint] | tuple[Waypoint, ...],
                       flavour: Flavour = DEFAULT_FLAVOUR, home: Waypoint | None = None,
                       home_alt_m: float = 0.0) -> "Mission":
        """Encode semantic waypoints; ``home`` defaults to the first waypoint."""
        waypoints = tuple(waypoints)
        if not waypoints:
            raise MissionInputError(f"Mission {vehicle_id}: no waypoints")
        home = home or Waypoint(waypoints[0].latitude_deg, waypoints[0].longitude_deg)
        items = waypoints_to_items(waypoints, flavour, home, home_alt_m)
        return cls(vehicle_id, flavour, items, home, waypoints, home_alt_m=float(home_alt_m))

    @property
    def nav_count(self) -> int:
        """Number of waypoints, home excluded."""
        return len(self.waypoints)

    def positions_deg(self) -> list[tuple[float, float]]:
        """(latitude_deg, longitude_deg) of the navigation items in order, home excluded."""
        start = 1 if autopilot_for(self.flavour).home_at_seq0 else 0
        return [(e7_to_deg(i.x), e7_to_deg(i.y)) for i in self.items[start:]
                if i.command == MAV_CMD_NAV_WAYPOINT and is_global(i.frame)]


def waypoints_to_items(waypoints: tuple[Waypoint, ...], flavour: str, home: Waypoint,
                       home_alt_m: float = 0.0) -> tuple[RawItem, ...]:
    autopilot = autopilot_for(flavour)
    items: list[RawItem] = []
    if autopilot.home_at_seq0:
        items.append(RawItem(seq=0, frame=MAV_FRAME_GLOBAL, command=MAV_CMD_NAV_WAYPOINT,
                             x=deg_to_e7(home.latitude_deg), y=deg_to_e7(home.longitude_deg),
                             z=float(home_alt_m)))
    speed: float | None = None
    backwards = False
    for wp in waypoints:
        if wp.reverse != backwards:
            items.append(_set_reverse(len(items), wp.reverse))
            backwards = wp.reverse
        if wp.speed_m_s is not None and wp.speed_m_s != speed:
            items.append(RawItem(seq=len(items), frame=MAV_FRAME_MISSION, command=MAV_CMD_DO_CHANGE_SPEED,
                                 param1=SPEED_TYPE_GROUND, param2=float(wp.speed_m_s), param3=-1.0))
            speed = wp.speed_m_s
        hold, yaw = autopilot.waypoint_params(wp.hold_s)  # what it will read back: verification compares like with like
        items.append(RawItem(seq=len(items), frame=MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                             command=MAV_CMD_NAV_WAYPOINT, param1=hold, param4=yaw,
                             x=deg_to_e7(wp.latitude_deg), y=deg_to_e7(wp.longitude_deg),
                             z=float(wp.relative_altitude_m)))
    if backwards:
        items.append(_set_reverse(len(items), False))
    return tuple(items)


def _set_reverse(seq: int, backwards: bool) -> RawItem:
    """``MAV_CMD_DO_SET_REVERSE``: param1 1 drives backwards to the waypoints after it, 0 forwards."""
    return RawItem(seq=seq, frame=MAV_FRAME_MISSION, command=MAV_CMD_DO_SET_REVERSE, param1=float(backwards))


def items_to_waypoints(items: tuple[RawItem, ...] | list[RawItem], flavour: str) -> tuple[Waypoint, ...]:
    """Decode the waypoints (other commands are kept only in the raw layer)."""
    out: list[Waypoint] = []
    pending_speed: float | None = None
    backwards = False
    home = autopilot_for(flavour).home_at_seq0
    for item in items:
        if home and item.seq == 0:
            continue
        if item.command == MAV_CMD_DO_CHANGE_SPEED and item.param2 > 0:
            pending_speed = float(item.param2)
        elif item.command == MAV_CMD_DO_SET_REVERSE:
            backwards = item.param1 == 1
        elif item.command in (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_TIME) and is_global(item.frame):
            hold = float(item.param1) if math.isfinite(item.param1) and item.param1 > 0 else 0.0
            out.append(Waypoint(e7_to_deg(item.x), e7_to_deg(item.y), float(item.z), pending_speed, hold,
                                backwards))
            pending_speed = None
    return tuple(out)


def with_flavour(mission: Mission, flavour: str) -> Mission:
    """The same waypoints encoded for another autopilot flavour (home at seq 0 or not)."""
    if flavour == mission.flavour:
        return mission
    if not mission.waypoints:
        raise MissionInputError(f"mission {mission.vehicle_id}: no waypoints to re-encode for {flavour}")
    home_alt = (mission.items[0].z if autopilot_for(mission.flavour).home_at_seq0 and mission.items
                else mission.home_alt_m)
    return Mission.from_waypoints(mission.vehicle_id, mission.waypoints, flavour, mission.home, home_alt)
