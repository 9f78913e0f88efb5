"""The vehicle bridge's assignments: each one's mission handed over to the rover
(:func:`mission_io.handover.hand_over`: settings, hold, upload verified, fence, start), then the
reply. A long mission for a skid-steered or car-like ArduPilot rover goes up as a first window, the
rover starts on it, and the whole mission follows while it drives (:mod:`fleet.window`).

:class:`AssignmentDesk` is the part of :class:`fleet.vehiclebridge.VehicleBridge` that does it (its
state, link and session are the bridge's).
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace
from typing import Callable

from fleet.errors import FleetError, RecordError
from fleet.records import Assignment, AssignmentReply
from fleet.window import first_items
from mission_io.paramchange import ParamChange

__all__ = ["AssignmentDesk", "waypoint_map", "STEP_RETRIES", "NOT_STARTED"]

log = logging.getLogger("fleet.bridge")

STEP_RETRIES = 8
"""Resends of one mission-protocol step before an upload, command or parameter exchange gives up:
at 20 % loss each way a step fails 36 % of the time, and with 3 resends about half the uploads of
20 items (verified) gave up on some step; with 8, one step in 10 000 does."""

NOT_STARTED = "not_started"  # the hold of a rover whose mission went up without a start (Assignment.held)


class AssignmentDesk:
    """Serves ``mtusp/fleet/<v>/mission`` for :class:`~fleet.vehiclebridge.VehicleBridge`."""

    def _work(self) -> None:
        while True:
            query = self._jobs.get()
            if query is None:
                return
            # A newer assignment queued behind this one supersedes it.
            while not self._jobs.empty():
                nxt = self._jobs.get()
                if nxt is None:
                    self._jobs.put(None)
                    break
                self._reply(query, AssignmentReply(self.config.vehicle, -1, False, error="superseded"))
                query = nxt
            rest = None
            try:
                reply, rest = self._assign(query)
            except Exception as exc:  # any failure goes back to the coordinator, named
                log.exception("assignment failed")
                reply = AssignmentReply(self.config.vehicle, -1, False, error=f"{type(exc).__name__}: {exc}")
            if self._unreported:  # what was set on the rover goes with the answer, failed or not
                reply = replace(reply, params_changed=tuple(self._unreported))
                self._unreported = []
            self._reply(query, reply)
            if rest is not None:
                try:
                    rest()
                except Exception:  # the worker goes on serving; the rover drives what it holds
                    log.exception("%s: uploading the rest of the mission failed", self.config.vehicle)

    def _reply(self, query, reply: AssignmentReply) -> None:
        try:
            query.reply(query.key_expr, reply.to_json())
        except Exception as exc:
            log.warning("cannot reply to assignment: %s", exc)
        finally:
            query.drop()

    def _assign(self, query) -> tuple[AssignmentReply, Callable[[], None] | None]:
        """Upload (verified) and start the assignment's mission, or its first window of it
        (:mod:`fleet.window`), by :func:`mission_io.handover.hand_over`; the reply, and what uploads
        the rest while the rover drives."""
        cfg = self.config
        payload = query.payload.to_bytes() if query.payload is not None else b""
        a = Assignment.from_json(payload)
        if a.vehicle != cfg.vehicle:
            raise RecordError(f"assignment for {a.vehicle!r} sent to bridge {cfg.vehicle!r}")
        held = self._held
        if held is not None and held[0] == payload:  # sent again: our answer was lost on the way
            log.info("%s: plan v%d sent again: already held, not uploaded again", cfg.vehicle, a.plan_version)
            return replace(held[1], upload_ns=0), None
        self._held = None
        self._end.rearm()        # a mission for a run: its end acts on the rover
        t0 = time.monotonic_ns()
        mission, head, wmap, last = self._missions(a)
        with self._state.lock:  # until the new mission is in, reached items map to nothing
            self._state.waypoint_of_seq = {}
            self._state.last_seq = -1
            self._state.mission_items = 0
            self._state.assigning = a.plan_version
        try:
            done = self._hand_over(a, head, wmap, last)
        finally:
            with self._state.lock:
                self._state.assigning = 0
        self.uploads += 1
        dt = time.monotonic_ns() - t0
        if head is mission:
            log.info("%s: plan v%d uploaded (%d items) in %.0f ms", cfg.vehicle, a.plan_version,
                     len(mission.items), dt / 1e6)
        else:
            log.info("%s: plan v%d: first %d of %d items uploaded in %.0f ms; the rest goes up while it drives",
                     cfg.vehicle, a.plan_version, len(head.items), len(mission.items), dt / 1e6)
        reply = AssignmentReply(cfg.vehicle, a.plan_version, True, items=len(mission.items), started=done.started,
                                upload_ns=dt, first_items=len(head.items))
        self._held = (payload, reply)
        steering = getattr(self._model(a), "steering", None)
        rest = None if head is mission else (
            lambda: self._extend(mission, a.plan_version, len(head.items), done.started, steering))
        return reply, rest

    def _hand_over(self, a: Assignment, head, wmap: dict[int, int], last: int):
        """:func:`mission_io.handover.hand_over` of ``head`` (the mission, or its first window) for ``a``."""
        from mission_io.handover import hand_over

        cfg = self.config
        return hand_over(self._link, cfg.sysid, head, vehicle=cfg.vehicle, timing=self._timing(),
                         settings=lambda: self._apply_nav(a), start=a.start, restart_held=not a.held,
                         on_uploaded=lambda d: self._installed(a, wmap, last, len(head.items), d.held),
                         fence=lambda: self._fence(a))

    def _fence(self, a: Assignment) -> str:
        """The run's fence on the autopilot (:mod:`fleet.fencing`); what it changed goes with the answer."""
        cfg = self.config
        try:
            return self._fences.ensure(self._link, cfg.sysid, a, self.frame, vehicle=cfg.vehicle,
                                       timeout_s=cfg.upload_timeout_s)
        finally:
            self._unreported += self._fences.take_changes()

    def _timing(self):
        """Every protocol step of a mission hand-over: ``upload_timeout_s``, :data:`STEP_RETRIES` resends."""
        from mission_io.handover import StepTiming

        return StepTiming(self.config.upload_timeout_s, STEP_RETRIES, 3.0)

    def _missions(self, a: Assignment):
        """The assignment's whole mission, what goes up before the start (all of it, or its first
        window: :func:`fleet.window.first_items`), item seq -> plan waypoint, and its last seq."""
        from mission_io import plan_to_missions
        from mission_io.items import Mission

        cfg = self.config
        mission = plan_to_missions(a.plan(), self.frame, cfg.flavour)[cfg.vehicle]
        wmap, last = waypoint_map(mission, len(a.waypoints_xy))
        model = self._model(a)
        first = len(mission.items) if not cfg.first_window else first_items(
            len(mission.items), wmap, a.waypoints_xy, flavour=cfg.flavour,
            steering=getattr(model, "steering", None), speed_m_s=getattr(model, "speed_m_s", None))
        head = mission if first == len(mission.items) else Mission(
            mission.vehicle_id, mission.flavour, mission.items[:first], mission.home, home_alt_m=mission.home_alt_m)
        return mission, head, wmap, last

    def _installed(self, a: Assignment, wmap: dict[int, int], last: int, items: int, held: bool) -> None:
        """The assignment's mission (its first ``items``) is on the rover: reached items map to its waypoints."""
        with self._state.lock:
            st = self._state
            st.plan_version = a.plan_version
            st.waypoint_of_seq = wmap   # of the whole mission: "finished" is its last item, not the window's
            st.last_seq = last
            st.waypoint_reached = -1
            st.finished = False
            st.active_seen = False
            st.mission_items = items
            st.fields.pop("mission_item_reached", None)
            if a.held:   # held before its start (even if it was driving: it is not restarted); a resume starts it
                st.held = NOT_STARTED
            elif a.start or held:
                st.held = None  # started: no longer held

    def _extend(self, mission, version: int, first: int, started: bool, steering: str | None) -> None:
        """Upload the whole of ``mission`` (verified) over its first ``first`` items while the rover
        drives them. A newer assignment waiting drops it (that one holds the rover and replaces
        the mission). A rover that reached the window's end before the rest was in stops there
        ("Mission Complete"): it is started again from the first item it lacked. Meanwhile such a
        rover's status says ``awaiting_mission`` (it waits for us, it is not stalled)."""
        with self._state.lock:
            self._state.window_end_seq = mission.items[first - 1].seq
        try:
            self._upload_rest(mission, version, first, started, steering)
        finally:
            with self._state.lock:
                self._state.window_end_seq = -1

    def _upload_rest(self, mission, version: int, first: int, started: bool, steering: str | None) -> None:
        from mission_io import start_mission, upload_mission

        cfg = self.config
        t0 = time.monotonic_ns()
        self._until_under_way(version, started, steering)
        for attempt in (1, 2, 3):
            if not self._jobs.empty() or self._stop.is_set():
                log.info("%s: plan v%d: the rest of the mission is not uploaded: a newer assignment waits",
                         cfg.vehicle, version)
                return
            try:
                upload_mission(self._link, cfg.sysid, mission, timeout_s=cfg.upload_timeout_s, retries=STEP_RETRIES,
                               verify=True, vehicle=cfg.vehicle, on_failure="leave")
                break
            except Exception as exc:  # the rover drives what it has; the stall monitor sees it stop
                level = logging.ERROR if attempt == 3 else logging.WARNING
                log.log(level, "%s: plan v%d: uploading the rest of the mission failed (attempt %d of 3): %s",
                        cfg.vehicle, version, attempt, exc)
                if attempt == 3:
                    return
        with self._state.lock:
            if self._state.plan_version != version:
                return
            self._state.mission_items = len(mission.items)
            reached = self._state.fields.get("mission_item_reached", -1)
            current = self._state.fields.get("mission_seq_current", -1)
        stopped = reached >= first - 1 and current <= first - 1
        log.info("%s: plan v%d: all %d items in after %.0f ms of driving%s", cfg.vehicle, version,
                 len(mission.items), (time.monotonic_ns() - t0) / 1e6,
                 "; it had stopped at the end of the first items: started again" if stopped and started else "")
        if stopped and started:
            start_mission(self._link, cfg.sysid, timeout_s=cfg.upload_timeout_s, vehicle=cfg.vehicle,
                          flavour=cfg.flavour, first_item=first)

    def _until_under_way(self, version: int, started: bool, steering: str | None) -> None:
        """A car's rest waits until it has reached its waypoint :data:`fleet.window.CAR_UNDER_WAY`
        (:func:`fleet.window.rest_after`; at most a minute): items received while it is still slow,
        turning onto its first legs, restart its command and loop it off its track."""
        from fleet.window import rest_after

        wait = rest_after(steering) if started else -1
        deadline = time.monotonic() + 60.0
        while wait > 0 and time.monotonic() < deadline and self._jobs.empty() and not self._stop.is_set():
            with self._state.lock:
                if self._state.plan_version != version or self._state.waypoint_reached >= wait:
                    return
            self._stop.wait(0.02)

    def _model(self, a: Assignment):
        """The vehicle model ``a``'s mission is driven by: the plan's (``a.vehicle_model``), or the
        bridge's own ``--vehicle-model`` when ``a`` carries none (an older coordinator); None for a
        bridge told no model, which leaves the rover's parameters alone."""
        own = self.config.vehicle_model
        if own is None or not a.carries_model:
            return own
        return a.vehicle_model

    def _apply_nav(self, a: Assignment) -> None:
        """Set the rover's navigation parameters for the vehicle model of ``a``'s plan (:meth:`_model`;
        once per model and waypoint radius); a rover that cannot drive the plan raises SteeringMismatchError."""
        from mission_io.navsettings import apply_nav_settings, shortest_leg_m, waypoint_radius_m
        from mission_io.params import VehicleParams

        cfg = self.config
        model = self._model(a)
        if model is None:
            return
        min_leg = shortest_leg_m(a.waypoints_xy)
        key = (model, waypoint_radius_m(model, min_leg))
        if key == self._nav_key:
            return
        params = VehicleParams(self._link, cfg.sysid, vehicle=cfg.vehicle, timeout_s=cfg.upload_timeout_s, retries=STEP_RETRIES,
                               heartbeat_timeout_s=max(cfg.heartbeat_timeout_s, 3.0))
        report = apply_nav_settings(params, model, vehicle=cfg.vehicle, min_leg_m=min_leg,
                                    keep_params=cfg.keep_params)
        self.nav_reports.append(report)
        self._unreported += [ParamChange.of(c) for c in report.changed]
        self._nav_key = key


def waypoint_map(mission, n_waypoints: int) -> tuple[dict[int, int], int]:
    """Mission item seq -> index of the plan waypoint it flies to, and the last item's seq.

    The navigation items (``MAV_CMD_NAV_WAYPOINT``, global frame) follow the plan's
    waypoints in order; ArduPilot's seq 0 is the home and maps to nothing.
    """
    from mission_io.autopilot import autopilot_for
    from mission_io.items import MAV_CMD_NAV_WAYPOINT, is_global

    out: dict[int, int] = {}
    k = 0
    home = autopilot_for(mission.flavour).home_at_seq0
    for item in mission.items:
        if home and item.seq == 0:
            continue
        if item.command == MAV_CMD_NAV_WAYPOINT and is_global(item.frame):
            out[item.seq] = k
            k += 1
    if k != n_waypoints:
        raise FleetError(f"mission {mission.vehicle_id} has {k} waypoints, the assignment {n_waypoints}")
    return out, (mission.items[-1].seq if mission.items else -1)
