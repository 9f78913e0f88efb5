"""The upload's check of where each rover stands before it gets a mission (``mtusp upload``).

:class:`StartGuard` is the ``preflight`` of :func:`mission_io.upload_many.upload_fleet`: it
reads the rover's position (:func:`mission_io.position.read_fix`), refuses a rover outside the
plan's map or on an obstacle (with ``--map``), and compares the position with the plan's start
by the rule of :func:`mission_io.position.start_tolerance_m` (``max(2 x waypoint radius, GPS
error)``, or ``--start-tolerance``). Farther away: with ``--approach`` an approach leg from where
it stands is planned through free space (:func:`mtusp.approach.approach_path`) and put in front
of its mission; with ``--start`` the rover is refused in one line; otherwise the outcome says so.
Nothing is changed on a refused rover.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from mission_io.position import StartRefusedError, gps_error_m, read_fix, start_tolerance_m


@dataclass(frozen=True)
class StartGuard:
    plan: object
    """The typed plan (:class:`mtusp.document.Plan`)."""
    frame: object
    """Its :class:`mission_io.geodesy.GeoFrame`."""
    waypoint_radius_m: dict
    """Vehicle -> the waypoint radius the upload sets for it."""
    area: object | None = None
    """The plan's map (``--map``), or None: no map checks, no approach."""
    tolerance_m: float | None = None
    """``--start-tolerance``: replaces the rule."""
    require: bool = False
    """``--start``: a rover too far from its start, or without a valid position, is refused."""
    approach: bool = False
    speed_m_s: float | None = None
    dwell_s: float = 0.0
    timeout_s: float = 3.0

    def __call__(self, vehicle: str, link, sysid: int, flavour: str, mission):
        fix = read_fix(link, sysid, flavour=flavour, timeout_s=self.timeout_s, vehicle=vehicle)
        if not fix.valid:
            if self.require or self.approach:
                raise StartRefusedError(f"{vehicle}: no valid position ({fix.why_invalid()}): its start cannot be "
                                        "checked, so it is not sent off")
            return mission, f"{vehicle}: position not checked against its start: {fix.why_invalid()}"
        x, y = self.frame.from_wgs84(fix.lat_deg, fix.lon_deg)
        where = f"at {fix.lat_deg:.7f},{fix.lon_deg:.7f}"
        if self.area is not None:
            from mtusp.approach import describe_placement

            why = describe_placement(self.area, x, y)
            if why:
                raise StartRefusedError(f"{vehicle} stands {why}, {where}: it gets no mission")
        start = self._vehicle_plan(vehicle).waypoints[0]
        dist = math.hypot(x - float(start[0]), y - float(start[1]))
        radius = float(self.waypoint_radius_m.get(vehicle, 0.25))
        tol = start_tolerance_m(radius, fix, self.tolerance_m)
        rule = ("--start-tolerance" if self.tolerance_m is not None else
                f"max(2 x waypoint radius {radius:g} m, GPS error {gps_error_m(fix):.2f} m)")
        if dist <= tol:
            return mission, f"{vehicle}: at its start ({dist:.2f} m off, tolerance {tol:.2f} m)"
        far = f"{vehicle} stands {dist:.1f} m from its plan's start (tolerance {tol:.2f} m: {rule})"
        if self.approach:
            mission, length_m = self._with_approach(vehicle, (x, y), mission)
            return mission, f"{far}: an approach of {length_m:.1f} m through free space put in front of its mission"
        if self.require:
            raise StartRefusedError(f"{far}; not started: drive it there, or give --approach --map MAP")
        return mission, f"{far}; --start would refuse it"

    def _vehicle_plan(self, vehicle: str):
        return next(v for v in self.plan.vehicles if v.id == vehicle)

    def _with_approach(self, vehicle: str, here_xy, mission):
        import numpy as np

        from mission_io.convert import plan_to_missions
        from mtusp.approach import approach_path
        from mtusp.document import VehiclePlan
        from mtusp.errors import PlanInputError

        if self.area is None:
            raise StartRefusedError(f"{vehicle}: --approach needs the plan's map (--map MAP)")
        vp = self._vehicle_plan(vehicle)
        try:
            leg = approach_path(self.area, here_xy, tuple(vp.waypoints[0]), self.plan.vehicle)
        except PlanInputError as exc:
            raise StartRefusedError(f"{vehicle}: {exc}") from None
        length_m = float(np.linalg.norm(np.diff(leg, axis=0), axis=1).sum())
        shift = len(leg) - 1
        joined = VehiclePlan(id=vp.id, waypoints=np.vstack([leg, vp.waypoints[1:]]),
                             surveillance=tuple(i + shift for i in vp.surveillance))
        one = dataclasses.replace(self.plan, vehicles=(joined,))
        return plan_to_missions(one, self.frame, mission.flavour, speed_m_s=self.speed_m_s,
                                dwell_s=self.dwell_s)[vehicle], length_m
