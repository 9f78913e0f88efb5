"""A rover's contact watch: did it run into another rover of its fleet during the last step?

After every simulation step the rover puts its new position into the shared world
(:mod:`fleet.mock.world`) and checks its motion over the step against every other rover's
(:func:`fleet.mock.contact.first_contact`). On contact it stops where the discs first touched,
as a crash would: :class:`ContactWatch` latches the fault, the rover goes to HOLD and says
``Collision with system N, centres D m apart`` (STATUSTEXT, severity CRITICAL), and tells the
other rover, which stops and says the same about this one. The fault holds the rover still
(and refuses the driving modes) until it is cleared by a disarm command. Two rovers that
already overlap when first seen (parked on top of each other) are not a collision until they
have been apart.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

from fleet.mock import geo
from fleet.mock.contact import Contact, distance_at, first_contact
from fleet.mock.world import World

log = logging.getLogger(__name__)

MIN_STEP_S = 0.02
"""Steps closer together than this are checked together (a burst of messages steps the rover often)."""


@dataclass(frozen=True)
class Collision:
    """The latched fault: whom the rover touched and how far apart the centres were."""

    other_sysid: int
    distance_m: float

    def text(self) -> str:
        """The STATUSTEXT (at most 50 characters)."""
        return f"Collision with system {self.other_sysid}, centres {self.distance_m:.2f} m apart"


class ContactWatch:
    """One rover's view of the shared floor."""

    def __init__(self, world: World, sysid: int, radius_m: float) -> None:
        self.world = world
        self.sysid = sysid
        self.radius_m = radius_m
        self.fault: Collision | None = None
        self._last: tuple[float, tuple[float, float]] | None = None   # (t_s, (lat_e7, lon_e7)) last checked
        self._touching: dict[int, bool] = {}   # per other rover seen: in contact at the end of the last check

    def step(self, t_s: float, at_e7: tuple[float, float]) -> tuple[Collision, tuple[float, float]] | None:
        """The rover is at ``at_e7`` at ``t_s``: check its move since the last check (at least
        ``MIN_STEP_S`` ago; sooner does nothing) and publish where it ends up. Returns a new fault
        and the position to stop at (where the discs first touched), or None."""
        if self._last is not None and t_s - self._last[0] < MIN_STEP_S:
            return None
        new = None
        hit = self.world.take_hit(self.sysid)
        if self.fault is None and hit is not None:
            new = (Collision(hit[0], hit[1]), hit[2])   # back to where the other saw it touch
            self._touching[hit[0]] = True
        elif self.fault is None and self._last is not None:
            new = self._check(self._last[0], self._last[1], t_s, at_e7)
        if new is not None:
            self.fault = new[0]
            at_e7 = new[1]
            log.warning("sysid %d: %s", self.sysid, self.fault.text())
        self._last = (t_s, at_e7)
        self.world.publish(self.sysid, self.radius_m, t_s, *at_e7)
        return new

    def clear(self) -> None:
        """A disarm command: the rover may drive again."""
        if self.fault is not None:
            log.info("sysid %d: collision fault cleared", self.sysid)
        self.fault = None

    def leave(self) -> None:
        self.world.leave(self.sysid)

    def _check(self, t0_s, start_e7, t1_s, end_e7) -> tuple[Collision, tuple[float, float]] | None:
        n1, e1 = geo.offset_ne_m(start_e7[0], start_e7[1], end_e7[0], end_e7[1])
        own = ((t0_s, 0.0, 0.0), (t1_s, n1, e1))
        best: tuple[Contact, int] | None = None
        for other in self.world.others(self.sysid):
            track = tuple((t, *geo.offset_ne_m(start_e7[0], start_e7[1], lat, lon))
                          for t, lat, lon in _window(other.samples, t0_s, t1_s))
            reach_m = self.radius_m + other.radius_m
            if other.sysid not in self._touching:    # first seen: overlapping already is parked, not a crash
                self._touching[other.sysid] = distance_at(own, track, t0_s) <= reach_m
            if self._touching[other.sysid]:
                self._touching[other.sysid] = distance_at(own, track, t1_s) <= reach_m
                continue
            c = first_contact(own, track, reach_m, t0_s, t1_s)
            if c is not None and (best is None or c.t_s < best[0].t_s):
                best = (c, other.sysid)
            self._touching[other.sysid] = c is not None
        if best is None:
            return None
        contact, other_sysid = best
        fault = Collision(other_sysid, contact.distance_m)
        self.world.report_hit(other_sysid, self.sysid, contact.distance_m,
                              geo.move_e7(start_e7[0], start_e7[1], *contact.other_ne_m))
        return fault, geo.move_e7(start_e7[0], start_e7[1], *contact.own_ne_m)


def _window(samples, t0_s: float, t1_s: float):
    """The samples (oldest first, times rising) that place a track within [t0_s, t1_s]: from the
    last at or before t0_s to the first at or after t1_s; the older and newer ones do not matter
    to :mod:`fleet.mock.contact` there, and each one kept is converted to metres."""
    lo, hi = 0, len(samples) - 1
    for i, sample in enumerate(samples):
        if sample[0] <= t0_s:
            lo = i
        if sample[0] >= t1_s:
            hi = i
            break
    return samples[lo:hi + 1]
