"""Driving a mission: the nav/do command sequencing of ``AP_Mission`` and the rover's motion.

The rover drives towards the current nav command's location the way ArduPilot Rover's
waypoint navigation does (:mod:`fleet.mock.dynamics`: speed and acceleration limits, corners
cut at "fast" waypoints, pivot turns for skid steering, a minimum turning circle for a car) and
counts it reached as ``AR_WPNav`` does (WP_RADIUS or past the waypoint), then holds for the
command's hold time. The waypoint after the current one is passed on (a fast waypoint) unless
the current one has a hold time. Do-commands between two nav commands run when the next nav
command starts (DO_CHANGE_SPEED, DO_JUMP with its repeat count, DO_SET_HOME, DO_SET_REVERSE:
the waypoints after it are driven to backwards, and the waypoint before it is a stop, not a fast
one; AUTO starts forwards); commands a rover
cannot execute are skipped with a STATUSTEXT, as ArduPilot does. Simulated time is passed in,
so a time scale only changes how much time each call covers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable

from fleet.mock import geo
from fleet.mock import items as it
from fleet.mock.dynamics import Driver
from fleet.mock.flavours.ardupilot import PERSONALITY as ARDUPILOT
from fleet.mock.personality import Personality
from fleet.mock.params import ParamTable
from fleet.mock.items import MissionItem

IDLE, RUNNING, STOPPED, COMPLETE = "idle", "running", "stopped", "complete"

_NAV_COMMANDS = frozenset({16, 17, 18, 19, 20, 21, 22, 30, 31, 82, 83, 84, 85, 92, 93, 94, 213})
_WP_SUBMODE = frozenset({16, 17, 19})                         # ModeAuto::do_nav_wp
_NAMES = {16: "WP", 17: "LoitUnlim", 18: "LoitTurns", 19: "LoitTime", 20: "RTL", 82: "SplineWP",
          93: "NavDelay", 213: "SetYawSpd"}


@dataclass
class Kinematics:
    """Where the rover is and how it moves (lat/lon in 1e-7 degrees, as floats)."""

    lat_e7: float
    lon_e7: float
    alt_m: float
    heading_deg: float = 0.0
    speed_m_s: float = 2.0          # set cruise speed
    speed_factor: float = 1.0       # a fault: it drives at this fraction of it (RoverSpec.speed_factor)
    vn_m_s: float = 0.0
    ve_m_s: float = 0.0
    fwd_m_s: float = 0.0            # speed along the heading (negative: reversing)
    yaw_rate_deg_s: float = 0.0
    driver: Driver | None = field(default=None, repr=False, compare=False)

    @property
    def cruise_m_s(self) -> float:
        """The speed it drives at: the set cruise speed, slowed by a fault."""
        return self.speed_m_s * self.speed_factor

    def stop(self) -> None:
        """Stop at once (disarm, HOLD, a fault)."""
        self.vn_m_s = self.ve_m_s = 0.0
        self.fwd_m_s = self.yaw_rate_deg_s = 0.0
        if self.driver is not None:
            self.driver.forget()

    def drive_towards(self, lat_e7: float, lon_e7: float, stop_short_m: float | None,
                      dt_s: float) -> tuple[float, bool]:
        """Drive for up to ``dt_s`` (GUIDED, RTL); returns (time used, arrived). With a driver
        the rover drives as in AUTO to a waypoint without a next one and ``stop_short_m`` is
        not used (WP_RADIUS is); without one it is a point mass stopping ``stop_short_m`` short."""
        if self.driver is not None:
            return self.driver.drive_to(self, (lat_e7, lon_e7), dt_s)
        stop_short_m = 1.0 if stop_short_m is None else stop_short_m
        north, east = geo.offset_ne_m(self.lat_e7, self.lon_e7, lat_e7, lon_e7)
        dist = math.hypot(north, east)
        if dist <= stop_short_m:
            self.stop()
            return 0.0, True
        speed = max(self.cruise_m_s, 1e-6)
        self.heading_deg = math.degrees(math.atan2(east, north)) % 360.0
        travel = dist - stop_short_m
        used = min(dt_s, travel / speed)
        step = speed * used
        self.lat_e7, self.lon_e7 = geo.move_e7(self.lat_e7, self.lon_e7, north / dist * step, east / dist * step)
        self.vn_m_s, self.ve_m_s = north / dist * speed, east / dist * speed
        arrived = used >= travel / speed - 1e-9
        return used, arrived


class Navigator:
    """Runs the mission stored in ``items()``; reports what happens through ``emit``.

    ``emit(event, **fields)`` events: "start", "nav" (index, command), "reached" (index,
    dist_m, hold_s: first arrival), "item_done" (index, command), "complete", "speed"
    (speed_m_s), "set_home" (lat_e7, lon_e7, alt_m or None), "delay" (seconds),
    "restarted" (ok: the running command was restarted after a mission change).
    """

    def __init__(self, *, first_index: int, acceptance_radius_m: float,
                 items: Callable[[], list[MissionItem]], emit: Callable[..., None],
                 personality: Personality = ARDUPILOT, home: Callable[[], tuple] = lambda: (0, 0, 0.0)) -> None:
        self.personality = personality
        self.flavour = self.personality.flavour
        self._home = home
        self._supported = self.personality.nav_commands
        self._loaded: tuple = ()
        self.first_index = first_index
        self.acceptance_radius_m = acceptance_radius_m
        self._items = items
        self._emit = emit
        self.state = IDLE
        self.nav_index: int | None = None
        self._next_start: int | None = None
        self._jumps: dict[int, int] = {}
        self._target: tuple[float, float] | None = None
        self._hold_s: float | None = 0.0        # None: forever
        self._reached = False
        self._held_s = 0.0
        self._next_location: tuple[float, float] | None = None

    # ---------------------------------------------------------------- control
    @property
    def running(self) -> bool:
        return self.state == RUNNING

    def start(self, kin: Kinematics, index: int | None = None) -> None:
        self._jumps.clear()
        self._driver(kin).set_reverse(kin, False)     # Rover's ModeAuto::_enter: set_reversed(false)
        self.state = RUNNING
        self._emit("start")
        start = index if index is not None else (self._next_start or self.first_index)
        self._next_start = None
        self._load_from(max(start, self.first_index), kin)

    def resume(self, kin: Kinematics) -> None:
        if self.state in (IDLE, COMPLETE) or self.nav_index is None or self._next_start is not None:
            self.start(kin)
            return
        self.state = RUNNING

    def stop(self) -> None:
        if self.state == RUNNING:
            self.state = STOPPED

    def set_current(self, seq: int, kin: Kinematics) -> bool:
        items = self._items()
        if not self.first_index <= seq < len(items):
            return False
        if self.state == RUNNING:
            self._load_from(seq, kin)
        else:
            self._next_start = seq
            self.nav_index = seq
        return True

    def mission_changed(self, kin: Kinematics, start_seq: int | None = None) -> None:
        """A new mission was stored while this one may be running.

        ArduPilot Rover (ModeAuto::update's mission change detector): if the mission runs and the
        rover drives to a waypoint whose item (or the next) changed, the command at the *same
        index* of the new mission is restarted ("Auto mission changed, restarted command"); the
        mission then goes on from there, it does not start over. PX4: a running mission restarts
        at ``start_seq`` (the uploaded item marked current). A stopped mission whose index no
        longer exists starts over when resumed.
        """
        items = self._items()
        count = len(items)
        if self.state == RUNNING and self.nav_index is not None:
            if not self.personality.restarts_command_on_change:
                self._load_from(start_seq or 0, kin)
                return
            current = items[self.nav_index] if self.nav_index < count else None
            was_wp = bool(self._loaded) and self._loaded[0].command in _WP_SUBMODE
            if was_wp or (current is not None and current.command in _WP_SUBMODE):
                if self._snapshot(self.nav_index) != self._loaded:
                    ok = 0 < self.nav_index < count
                    self._emit("restarted", ok=ok)
                    if ok:
                        self._load_from(self.nav_index, kin)
            return
        if self.nav_index is not None and self.nav_index >= count:
            self.nav_index = None
            self.state = IDLE
        if self._next_start is not None and self._next_start >= count:
            self._next_start = None   # a set current past the new end is forgotten (SITL: starts at 1)

    def _snapshot(self, index: int) -> tuple:
        """The items at ``index`` and after it, without their seq: what the change detector compares."""
        items = self._items()
        return tuple(replace(i, seq=0, current=0) for i in items[index:index + 2])

    # --------------------------------------------------------------- stepping
    def step(self, kin: Kinematics, dt_s: float, can_move: bool) -> None:
        """Advance the mission by ``dt_s`` simulated seconds."""
        driver = self._driver(kin)
        guard = 0
        while self.state == RUNNING and dt_s > 1e-9 and guard < 1000:
            guard += 1
            if not self._reached:
                if self._target is None:
                    self._arrive(kin, 0.0)
                    continue
                if not can_move:
                    kin.stop()
                    return
                if driver.destination_e7 != self._target:
                    driver.set_destination(kin, self._target, self._next_location)
                used, arrived = driver.advance(kin, dt_s)
                dt_s -= used
                if arrived:
                    north, east = geo.offset_ne_m(kin.lat_e7, kin.lon_e7, *self._target)
                    self._arrive(kin, math.hypot(north, east))
                continue
            if self._hold_s is None:
                driver.brake(kin, dt_s)
                return
            remaining = self._hold_s - self._held_s
            if remaining > dt_s:
                self._held_s += dt_s
                driver.brake(kin, dt_s)
                return
            if remaining > 0:
                driver.brake(kin, remaining)
            dt_s -= max(remaining, 0.0)
            self._finish_current(kin)
        if self.state != RUNNING:
            if can_move and self.state == COMPLETE and dt_s > 1e-9:
                driver.brake(kin, dt_s)          # slows to a stop after the last waypoint
            else:
                kin.stop()

    def _driver(self, kin: Kinematics) -> Driver:
        if kin.driver is None:                  # a bare Kinematics (tests): default skid rover
            table = ParamTable.defaults(self.personality, speed_m_s=kin.speed_m_s, radius_m=self.acceptance_radius_m)
            kin.driver = Driver(table.drive)
        return kin.driver

    def _location_after(self, index: int) -> tuple[float, float] | None:
        """The next nav command's location if the rover need not stop at ``index`` (Rover's
        do_nav_wp: no hold time there and a next waypoint with a location), else None."""
        items = self._items()
        for item in items[index + 1:index + 50]:
            if item.command in (it.CMD_DO_JUMP, it.CMD_DO_SET_REVERSE):
                return None
            if item.command not in _NAV_COMMANDS:
                continue
            if item.command in _WP_SUBMODE and not (item.x == 0 and item.y == 0):
                return float(item.x), float(item.y)
            return None
        return None

    def target(self) -> tuple[float, float] | None:
        return self._target

    # ---------------------------------------------------------------- internal
    def _arrive(self, kin: Kinematics, dist_m: float) -> None:
        self._reached = True
        self._held_s = 0.0
        self._emit("reached", index=self.nav_index, dist_m=dist_m, hold_s=self._hold_s)

    def _finish_current(self, kin: Kinematics) -> None:
        command = self._items()[self.nav_index].command if self.nav_index < len(self._items()) else 0
        self._emit("item_done", index=self.nav_index, command=command)
        self._load_from(self.nav_index + 1, kin)

    def _complete(self, kin: Kinematics) -> None:
        self.state = COMPLETE
        self._target = None
        self._emit("complete")

    def _load_from(self, index: int, kin: Kinematics) -> None:
        """Run do-commands from ``index`` and start the first nav command found."""
        items = self._items()
        guard = 0
        while guard < 1000:
            guard += 1
            if index >= len(items):
                self._complete(kin)
                return
            item = items[index]
            if item.command == it.CMD_DO_JUMP:
                index = self._jump(index, item)
                continue
            if item.command not in _NAV_COMMANDS:
                self._do_command(item, kin)
                if self.personality.reports_do_items:   # Rover's verify_command_callback reports them
                    self._emit("item_done", index=index, command=item.command)
                index += 1
                continue
            if item.command not in self._supported:
                index += 1          # start_command() refuses it: AP_Mission moves on silently
                continue
            self._start_nav(index, item, kin)
            return
        self._complete(kin)

    def _jump(self, index: int, item: MissionItem) -> int:
        target, times = int(item.param1), int(item.param2)
        if target <= 0 or target >= len(self._items()):
            return index + 1
        if times < 0:
            return target
        done = self._jumps.get(index, 0)
        if done < times:
            self._jumps[index] = done + 1
            return target
        return index + 1

    def _do_command(self, item: MissionItem, kin: Kinematics) -> None:
        if item.command == it.CMD_DO_CHANGE_SPEED and item.param2 > 0:
            self._emit("speed", speed_m_s=float(item.param2))
        elif item.command == it.CMD_DO_SET_REVERSE:
            self._driver(kin).set_reverse(kin, item.param1 == 1)
            self._emit("reverse", on=item.param1 == 1)
        elif item.command == 179:  # DO_SET_HOME
            if item.param1 >= 0.5:
                self._emit("set_home", lat_e7=item.x, lon_e7=item.y, alt_m=item.z)
            else:
                self._emit("set_home", lat_e7=kin.lat_e7, lon_e7=kin.lon_e7, alt_m=None)

    def _start_nav(self, index: int, item: MissionItem, kin: Kinematics) -> None:
        self.nav_index = index
        self._loaded = self._snapshot(index)
        self._reached = False
        self._held_s = 0.0
        self._hold_s = 0.0
        self._next_location: tuple[float, float] | None = None
        self._emit("nav", index=index, command=item.command, name=_NAMES.get(item.command, str(item.command)))
        if item.command == it.CMD_NAV_RETURN_TO_LAUNCH:
            # Rover: RTL inside AUTO (ModeAuto::start_RTL); done once home is reached
            lat, lon, _ = self._home()
            self._target = (float(lat), float(lon))
            return
        if item.command in (93, 213):  # NAV_DELAY, SET_YAW_SPEED: no location
            self._target = None
            self._hold_s = max(float(item.param1), 0.0) if item.command == 93 else 0.0
            if item.command == 93:
                self._emit("delay", seconds=self._hold_s)
            return
        if item.x == 0 and item.y == 0:
            self._target = (kin.lat_e7, kin.lon_e7)  # lat/lon 0: "here"
        else:
            self._target = (float(item.x), float(item.y))
        if item.command == it.CMD_NAV_LOITER_UNLIM:
            self._hold_s = None
        elif item.command in (it.CMD_NAV_WAYPOINT, it.CMD_NAV_LOITER_TIME, 82):
            self._hold_s = max(float(item.param1), 0.0)
        if item.command == it.CMD_NAV_WAYPOINT and not self._hold_s:
            self._next_location = self._location_after(index)
        self._driver(kin).set_destination(kin, self._target, self._next_location)
