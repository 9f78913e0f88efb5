"""The coordinator's Zenoh session: statuses, liveliness and MAVLink in; plans and events out.

Samples are decoded here, at the boundary, and handed on as typed values to the callbacks
(any Zenoh thread): ``on_status(status, received_ns)``, ``on_alive(vehicle, present,
received_ns)`` and, when given, ``on_mavlink(vehicle, direction, raw, t_ns)`` (the order of
``RunLog.mavlink``). Times
``received_ns`` are monotonic. Bad samples are logged and dropped.

The session's own connectivity (:mod:`fleet.connectivity`) goes to ``on_link(online,
now_ns)``: a coordinator that reaches the fleet through routers tells "my router went" from
"this rover went". Before a liveliness DELETE is handed on, the session's transports are
checked, so a link loss is reported first whenever Zenoh already knows it.
"""

from __future__ import annotations

import json
import logging
import time
from typing import Callable

from fleet import keys
from fleet.errors import RecordError
from fleet.events import FleetEvent
from fleet.connectivity import Connectivity, LinkPeers, describe
from fleet.records import VehicleStatus
from fleet.roster import Roster
from fleet.zconfig import Effective, ZenohSettings, effective, open_session, undeclare_all

log = logging.getLogger(__name__)


class FleetLink:
    """Opens the session, subscribes, publishes; ``session`` is the open ``zenoh.Session`` (or None)."""

    def __init__(self, settings: ZenohSettings, *, on_status: Callable[[VehicleStatus, int], None],
                 on_alive: Callable[[str, bool, int], None],
                 on_mavlink: Callable[[str, str, bytes, int], None] | None = None,
                 on_link: Callable[[bool, int], None] | None = None) -> None:
        self.settings = settings
        self._on_status = on_status
        self._on_alive = on_alive
        self._on_mavlink = on_mavlink
        self._on_link = on_link
        self.session = None
        self.connectivity: Connectivity | None = None
        self.effective: Effective = effective(settings)
        self._subs: list = []
        self._current_plan: str | None = None
        self.roster = Roster()

    def open(self) -> None:
        """Open the session and subscribe (bridges may connect from now on); a second call does nothing."""
        if self.session is not None:
            return
        s = self.session = open_session(self.settings)
        self.connectivity = Connectivity(s, upstream=self.effective.upstream,
                                         on_change=self._on_link or (lambda up, now: None))
        self._subs = [s.declare_subscriber(keys.ALL_STATUS, self._status),
                      s.liveliness().declare_subscriber(keys.ALL_ALIVE, self._alive, history=True)]
        if self._on_mavlink is not None:
            self._subs.append(s.declare_subscriber(keys.ALL_MAVLINK, self._mavlink))
        # the current plan on request, for whoever joins late (mtusp status)
        self._subs.append(s.declare_queryable(keys.PLAN, self._answer_plan))
        # every vehicle heard, the lost ones with since when (mtusp status)
        self._subs.append(s.declare_queryable(keys.ROSTER, lambda q: q.reply(keys.ROSTER, self.roster.to_json())))

    @property
    def upstream(self) -> bool:
        """True when the fleet is reached through routers (or peers we connect to), not through us."""
        return self.effective.upstream

    def peers(self) -> LinkPeers:
        """The routers and peers the session is connected to now."""
        return describe(self.session) if self.session is not None else LinkPeers(routers=(), peers=())

    def check_link(self) -> bool:
        """Poll the session's own connectivity (reports a change to ``on_link``); whether it is online."""
        return self.connectivity.check() if self.connectivity is not None else False

    def close(self) -> None:
        if self.session is None:
            return
        if self.connectivity is not None:
            self.connectivity.close()
            self.connectivity = None
        undeclare_all(self._subs)
        self.session.close()
        self.session = None

    # -- out ------------------------------------------------------------------------------------
    def publish_event(self, event: FleetEvent) -> None:
        """``event`` on ``mtusp/events`` (a failed put is logged, never raised); a loss or a
        readmission also goes to the roster."""
        self.roster.on_event(event)
        if self.session is None:
            return
        try:
            self.session.put(keys.EVENTS, event.to_json())
        except Exception as exc:
            log.debug("event publish failed: %s", exc)

    def publish_plan(self, *, version: int, reason: str, plan_json: dict) -> None:
        """``{"version", "reason", "plan"}`` on ``mtusp/plan``; also the answer to a query of that key."""
        payload = json.dumps({"version": version, "reason": reason, "plan": plan_json})
        self._current_plan = payload
        if self.session is not None:
            self.session.put(keys.PLAN, payload)

    def _answer_plan(self, query) -> None:
        payload = self._current_plan
        if payload is not None:
            query.reply(keys.PLAN, payload)

    # -- in (Zenoh threads) ---------------------------------------------------------------------
    def _status(self, sample) -> None:
        now = time.monotonic_ns()
        try:
            status = VehicleStatus.from_json(sample.payload.to_bytes())
        except RecordError as exc:
            log.warning("bad status on %s: %s", sample.key_expr, exc)
            return
        self.roster.on_status(status)
        self._on_status(status, now)

    def _alive(self, sample) -> None:
        import zenoh

        now = time.monotonic_ns()
        try:
            vehicle = keys.vehicle_of(str(sample.key_expr))
        except ValueError:
            return
        present = sample.kind == zenoh.SampleKind.PUT
        if not present and self.connectivity is not None:
            self.connectivity.check(now)  # our own link first, if it is what went
        self._on_alive(vehicle, present, now)

    def _mavlink(self, sample) -> None:
        from fleet.mavframe import unpack_mavlink

        try:
            vehicle = keys.vehicle_of(str(sample.key_expr))
            direction, t_ns, raw = unpack_mavlink(sample.payload.to_bytes())
        except (ValueError, RecordError):
            return
        self._on_mavlink(vehicle, direction, raw, t_ns)
