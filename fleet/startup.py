"""The start of a run: wait until every vehicle's bridge is alive with a position (saying every so
often what is still missing and why), check the starts, make (or take) the first plan and assign it.
"""

from __future__ import annotations

import logging
import time

from fleet.dropout import Loss
from fleet.errors import FleetLost
from fleet.events import FleetUp, Waiting
from fleet.replan import PlanRequest, checked_starts, given_plan, make_plan, start_allowance_m
from fleet.seen import SeenTracker
from fleet.variants import Cause, PlanReason
from mtusp.grid import reachable_from_points

log = logging.getLogger(__name__)

WAITING_EVERY_S = 3.0  # while the fleet comes up, say every so often what is still missing


class NotAllUp(Exception):
    """A scenario vehicle never came up and ``allow_missing`` is off: the run ends before any start."""


class StartUp:
    """The :class:`fleet.coordinator.Coordinator`'s part that brings the fleet up and sends it off."""

    def _start(self) -> list[Loss]:
        """Wait for the fleet, make the first plan, assign it; the losses found on the way."""
        cfg = self.config
        lease_ms = self.link.effective.lease_ms
        if lease_ms is not None and lease_ms / 1000 >= cfg.status_timeout_s:
            log.warning("zenoh lease %d ms is not shorter than status_timeout_s %.1f s: a hung router may "
                        "be taken for silent rovers", lease_ms, cfg.status_timeout_s)
        self._emit(Waiting(vehicles=self.vehicle_ids))
        present = self._wait_for_fleet()
        # where we listen and who we are connected to, once the bridges had their chance to connect
        self._emit(self._link_event(self.link.check_link() or not self.link.upstream, time.monotonic_ns()))
        missing = [v for v in self.vehicle_ids if v not in present]
        self.missing = {v: self._why_not_up(v) for v in missing}
        for v in missing:
            self._declare(v, Cause.LIVELINESS, time.monotonic_ns(), f"never came up: {self.missing[v]}", immediate=True)
        if not present:
            raise FleetLost(f"no vehicle came up within {cfg.startup_timeout_s} s: "
                            + "; ".join(f"{v}: {why}" for v, why in self.missing.items()))
        starts = checked_starts(self.area, {v: self._position(v) for v in present},
                                start_allowance_m(self.area, cfg.vehicle_model))
        self.tracker = SeenTracker(self.area, cfg.sensor_range_m, reachable_from_points(self.area, list(starts.values())))
        for v, (x, y) in starts.items():
            self.tracker.add(v, x, y)
        self.tracker.update()
        self._emit(FleetUp(vehicles=tuple(present), missing=tuple(missing)))
        if missing and not cfg.allow_missing:
            raise NotAllUp()
        if self._warm is not None and self.first_plan is None:
            self._warm.wait()
        request = PlanRequest(vehicle_ids=tuple(present), starts_m=tuple(starts[v] for v in present),
                              params=cfg.plan_params(cfg.plan_seconds), unseen=self.tracker.unseen())
        outcome = make_plan(self.area, request) if self.first_plan is None else given_plan(self.first_plan, request)
        self._adopt(outcome, PlanReason.INITIAL)
        failed = self._assign_all()
        pending = self._take_early_losses()
        pending += [l for l in (self._declare(f.vehicle, Cause.ASSIGNMENT, time.monotonic_ns(), f.error)
                                for f in failed) if l]
        return pending

    def _wait_for_fleet(self) -> list[str]:
        t0 = time.monotonic()
        deadline = t0 + self.config.startup_timeout_s
        next_say = t0 + WAITING_EVERY_S
        while True:
            with self._lock:
                ready = [v for v in self.vehicle_ids if v in self._alive
                         and self._vehicles[v].status is not None and self._vehicles[v].status.has_position]
                why = tuple(self._why_not_up(v, locked=True) for v in self.vehicle_ids if v not in ready)
                now = time.monotonic()
                # the time our own link was down does not count against the rovers
                left = deadline + self.detector.down_s_between(int(t0 * 1e9), int(now * 1e9)) - now
                if len(ready) == len(self.vehicle_ids) or left <= 0 or self._stop.is_set():
                    return ready
                if now < next_say:
                    self._alive_changed.wait(min(left, 0.2, next_say - now))
                    continue
            next_say = now + WAITING_EVERY_S
            self._emit(Waiting(vehicles=self.vehicle_ids, missing=tuple(v for v in self.vehicle_ids if v not in ready),
                               why=why, waited_s=round(now - t0, 1), timeout_s=self.config.startup_timeout_s))
