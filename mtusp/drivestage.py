"""The shaping stage: every route shaped into the path its vehicle drives, anytime by the plan's deadline.

:func:`drive_within` shapes each vehicle's taut polyline (:func:`mtusp.drivable.shape_path`) first,
then, while the deadline allows, repairs what a car still cannot drive: the stretches about an
undrivable leg routed on the car's pose lattice (:mod:`mtusp.carroute`), then the viewpoints there moved
where the car reaches them and sees the same (:mod:`mtusp.carrepair`). What the deadline left out is
said in its result's ``cut``, which the plan's log line carries (:meth:`mtusp.budget.Budget.say_if_late`).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass

import numpy as np

from mtusp.area import Area
from mtusp.drivable import DrivenPath, shape_path
from mtusp.variants import Steering
from mtusp.vehicle import VehicleModel

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Driven:
    """The shaped plans (:class:`~mtusp.document.VehiclePlan`), the legs still undrivable (id -> legs), and
    what the deadline cut of the shaping (for the plan's log line)."""

    vehicles: tuple
    undrivable: dict
    cut: tuple[str, ...] = ()


def drive_paths(area: Area, vehicles: tuple, vehicle: VehicleModel, seen_range_m: float | None = None,
                deadline: float | None = None) -> tuple[tuple, dict[str, tuple[tuple[int, int], ...]]]:
    """Each :class:`~mtusp.document.VehiclePlan` with its waypoints shaped for ``vehicle``, and the undrivable
    legs (:func:`drive_within`'s, without what it cut)."""
    d = drive_within(area, vehicles, vehicle, seen_range_m, deadline)
    return d.vehicles, d.undrivable


def drive_within(area: Area, vehicles: tuple, vehicle: VehicleModel, seen_range_m: float | None = None,
                 deadline: float | None = None) -> Driven:
    """Each :class:`~mtusp.document.VehiclePlan` shaped for ``vehicle``, anytime by ``deadline``
    (``time.monotonic()``; None: none).

    The surveillance indices follow the viewpoints into the new waypoints. Every path is shaped first
    (a car's undrivable legs tried again with more places to reverse while before the deadline); then,
    while before it, a car's undrivable legs are repaired (:func:`_repair_car`: routed on the car's
    lattice, its viewpoints moved where it reaches them and sees the same, for which ``seen_range_m``,
    the range the views were made for, is needed). What the deadline left out is in ``cut``.
    """
    from mtusp.carsites import PoseLattice

    def late() -> bool:
        return deadline is not None and time.monotonic() > deadline

    shaped, skipped = [], 0
    for vp in vehicles:
        retry = not late()
        shaped.append(shape_path(area, vp.waypoints, tuple(vp.surveillance), vehicle, retry))
        skipped += int(not retry and bool(shaped[-1].undrivable))
    lattice, unrepaired = None, []
    kept = [d.waypoints[[0, *d.surveillance]] for d in shaped]   # what the shaping keeps exactly
    for n, (vp, d) in enumerate(zip(vehicles, shaped)):
        if not d.undrivable or vehicle.steering != Steering.CAR:
            continue
        if late():
            unrepaired.append(f"{vp.id} ({len(d.undrivable)} legs)")
            continue
        lattice = lattice or PoseLattice.build(area, area.free, float(vehicle.turn_radius_m))
        elsewhere = np.concatenate([p for m, p in enumerate(kept) if m != n] or [np.zeros((0, 2))])
        shaped[n] = _repair_car(area, vp, vehicle, d, lattice, seen_range_m, elsewhere, deadline)
        kept[n] = shaped[n].waypoints[[0, *shaped[n].surveillance]]
    out, undrivable = [], {}
    for vp, d in zip(vehicles, shaped):
        out.append(dataclasses.replace(vp, waypoints=d.waypoints, surveillance=d.surveillance, reverse=d.reverse))
        if d.undrivable:
            undrivable[vp.id] = d.undrivable
            log.warning("%s: %d legs cannot be driven by a car with turning radius %.2f m", vp.id,
                        len(d.undrivable), vehicle.turn_radius_m)
    cut = ((f"the car's retry of undrivable legs on {skipped} paths shaped after the deadline",) if skipped else ()) \
        + ((f"the car's repairs of {', '.join(unrepaired)}",) if unrepaired else ())
    return Driven(tuple(out), undrivable, cut)


REPAIR_ROUNDS = 3   # rounds of routing on the lattice and moving viewpoints, while they help


def _repair_car(area: Area, vp, vehicle: VehicleModel, d: DrivenPath, lattice, seen_range_m: float | None,
                elsewhere: np.ndarray, deadline: float | None) -> DrivenPath:
    """A car's shaped path ``d`` with fewer undrivable legs where that can be had: the stretches about them
    routed on the car's lattice (:mod:`mtusp.carroute`), then their viewpoints moved where the car reaches
    them and sees the same (:mod:`mtusp.carrepair`; needs ``seen_range_m``), again while that helps."""
    from mtusp.carrepair import move_viewpoints
    from mtusp.carroute import reroute_legs

    def shape(w, s):
        return shape_path(area, w, s, vehicle)

    polyline = (vp.waypoints, tuple(vp.surveillance))
    for _ in range(REPAIR_ROUNDS):
        before = len(d.undrivable)
        *polyline, d = reroute_legs(area, *polyline, vehicle, d, shape, lattice, deadline)
        if d.undrivable and seen_range_m is not None:
            *polyline, d = move_viewpoints(area, *polyline, vehicle, seen_range_m, d, shape, deadline, elsewhere)
        if not d.undrivable or len(d.undrivable) >= before or (deadline is not None and time.monotonic() > deadline):
            break
    return d
