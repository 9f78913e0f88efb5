"""The plan document (map metres) -> one :class:`~mission_io.items.Mission` per vehicle (WGS84).

Decisions (documented in docs/missions.md):

* ``waypoints[0]``, the start, is kept as the first waypoint of the mission. The rover is
  already there, so the autopilot reaches it at once; keeping it makes the waypoint
  numbering of the mission follow the plan's, lets a dwell at a surveillance point 0
  happen, and puts the rover on the planned route if it has drifted since planning.
  It is also the planned home (ArduPilot's seq 0).
* ``speed_m_s`` becomes one ``MAV_CMD_DO_CHANGE_SPEED`` before the first waypoint.
* ``dwell_s`` > 0 becomes the hold time (``param1``) of each surveillance waypoint.
* The waypoints of a vehicle's ``reverse`` are driven to backwards: ``MAV_CMD_DO_SET_REVERSE``
  1 before each run of them, 0 after it (:mod:`mission_io.items`).
* A timed plan's ``holds_s`` (the deconfliction's waits, whole seconds) add to that hold time:
  ``MAV_CMD_NAV_WAYPOINT`` param1 is the hold time in seconds on ArduPilot Rover (whole seconds:
  AP_Mission keeps a uint16) and on PX4 alike; the rover stops at such a waypoint, waits, and
  goes on (the first waypoint's hold is the departure offset).
* Altitudes: waypoints at 0 m relative to home (ground vehicles); the home item carries
  the frame origin's altitude ``frame.alt_m`` plus the tangent plane's rise there.
"""

from __future__ import annotations

import math

from mission_io.autopilot import autopilot_for
from mission_io.errors import MissionInputError
from mission_io.geodesy import GeoFrame
from mission_io.flavour import DEFAULT_FLAVOUR, Flavour
from mission_io.items import Mission, Waypoint
from mtusp.document import Plan

__all__ = ["plan_to_missions"]


def plan_to_missions(plan: Plan, frame: GeoFrame, flavour: Flavour = DEFAULT_FLAVOUR,
                     speed_m_s: float | None = None, dwell_s: float = 0.0) -> dict[str, Mission]:
    """Each vehicle's waypoint polyline -> its mission, keyed by vehicle id (plan order).

    ``plan`` is the typed plan document; read a plan file with
    :meth:`mtusp.document.Plan.from_json`, which refuses a bad one naming the field.
    """
    if not isinstance(plan, Plan):
        raise MissionInputError(f"plan of type {type(plan).__name__} not understood: an mtusp.document.Plan "
                                "is expected (read plan JSON with Plan.from_json)")
    flavour = Flavour(flavour)
    if speed_m_s is not None and not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise MissionInputError(f"speed_m_s={speed_m_s} must be > 0 or None")
    if not (math.isfinite(dwell_s) and dwell_s >= 0):
        raise MissionInputError(f"dwell_s={dwell_s} must be >= 0")
    missions: dict[str, Mission] = {}
    for vehicle in plan.vehicles:
        xy = vehicle.waypoints
        surv = set(vehicle.surveillance)
        back = set(vehicle.reverse)
        if back and not autopilot_for(flavour).reverse:
            raise MissionInputError(f"{vehicle.id}: its plan drives {len(back)} waypoints backwards, which a "
                                    f"{flavour} mission cannot carry (MAV_CMD_DO_SET_REVERSE is ArduPilot Rover's); "
                                    "plan it with --no-reverse")
        holds = vehicle.holds_s or (0.0,) * len(xy)
        lat, lon, _ = frame.to_wgs84(xy[:, 0], xy[:, 1])
        _, _, home_alt = frame.to_wgs84(float(xy[0, 0]), float(xy[0, 1]))
        waypoints = [
            Waypoint(float(lat[i]), float(lon[i]), 0.0,
                     speed_m_s if i == 0 else None,
                     (float(dwell_s) if i in surv else 0.0) + float(holds[i]), i in back)
            for i in range(len(xy))
        ]
        home = Waypoint(float(lat[0]), float(lon[0]))
        missions[vehicle.id] = Mission.from_waypoints(vehicle.id, waypoints, flavour, home,
                                                    round(float(home_alt), 3))
    return missions
