"""The records of the live state of a fleet run (:mod:`fleet.livestate`): typed, frozen, read by
every viewer. Their JSON form is :mod:`fleet.livewire`."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

__all__ = ["RoverState", "MapView", "RoverView", "LogLine", "LiveSnapshot", "LiveDelta", "UNSEEN"]

UNSEEN = -1
"""The owner of a cell no rover has seen yet (:attr:`LiveSnapshot.seen_by`)."""


class RoverState(str, Enum):
    """What a rover is doing, as a viewer shows it."""

    WAITING = "waiting"     # heard, no mission of the plan yet
    DRIVING = "driving"
    HELD = "held"           # live separation holds it for another rover (a wait)
    STALLED = "stalled"     # not progressing (fleet.progress)
    DONE = "done"           # its mission finished
    LOST = "lost"           # declared lost, or its liveliness token gone


@dataclass(frozen=True)
class MapView:
    """The occupancy grid: ``free[r, c]`` (row 0 the northern row), cells of ``resolution_m``, the
    lower-left corner at ``origin_m`` in the map frame."""

    free: np.ndarray
    resolution_m: float
    origin_m: tuple[float, float]
    name: str = ""

    @property
    def shape(self) -> tuple[int, int]:
        return self.free.shape


@dataclass(frozen=True)
class RoverView:
    """One rover now. ``track``: where it has been (map metres, thinned); ``route``: the waypoints of
    its plan still ahead; ``reached``/``waypoints``: its progress through them."""

    vehicle: str
    index: int
    """Its place in :attr:`LiveSnapshot.vehicles` (the owner number of the cells it saw first)."""
    state: RoverState
    x_m: float | None
    y_m: float | None
    heading_deg: float | None
    """The autopilot's compass heading (clockwise from north)."""
    yaw_deg: float | None
    """The heading in the map frame: degrees counter-clockwise from its x axis."""
    mode: str
    armed: bool
    battery_pct: float | None
    battery_v: float | None
    reached: int
    waypoints: int
    plan_version: int
    radius_m: float
    track: tuple[tuple[float, float], ...]
    route: tuple[tuple[float, float], ...]
    detail: str = ""
    """Why it is held, stalled or lost."""

    @property
    def progress(self) -> float:
        """The share of its waypoints reached (0 without a plan)."""
        return min(1.0, (self.reached + 1) / self.waypoints) if self.waypoints else 0.0


@dataclass(frozen=True)
class LogLine:
    time_ns: int
    kind: str
    text: str


@dataclass(frozen=True)
class LiveSnapshot:
    seq: int
    map: MapView
    vehicles: tuple[str, ...]
    rovers: tuple[RoverView, ...]
    seen_by: np.ndarray
    """Per cell, the index in ``vehicles`` of the rover that saw it first; :data:`UNSEEN` for none (read-only)."""
    routes: tuple[tuple[str, tuple[tuple[float, float], ...]], ...]
    """Each vehicle's whole route in the plan in force."""
    plan_version: int | None
    plan_reason: str
    coverage: float | None
    log: tuple[LogLine, ...]
    outcome: str | None
    """The run's outcome once it finished (the page stays viewable); None while it runs."""


@dataclass(frozen=True)
class LiveDelta:
    seq: int
    vehicles: tuple[str, ...]
    rovers: tuple[RoverView, ...]
    """The rovers whose record changed since the last delta, whole."""
    seen_cells: np.ndarray
    """Newly seen cells: an (n, 2) int array of (flat cell index r * width + c, owner index)."""
    tracks_added: tuple[tuple[str, int, tuple[tuple[float, float], ...]], ...]
    """Per rover that moved, ``(vehicle, start, points)``: its track from index ``start`` on is now
    ``points`` (the points it gained; from 0, the whole track, when it was thinned)."""
    plan_version: int | None
    plan_reason: str
    plan_changed: bool
    routes: tuple[tuple[str, tuple[tuple[float, float], ...]], ...]
    """With ``plan_changed``: each vehicle's whole route in the new plan (else empty)."""
    coverage: float | None
    log: tuple[LogLine, ...]
    outcome: str | None

    reset: bool = False
    """The state was started again (a replay sought back): take a new snapshot, not this delta."""
