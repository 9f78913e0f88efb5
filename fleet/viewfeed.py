"""The reader of a running fleet for its viewers: the Zenoh subscriptions that ``mtusp status``
and the live views (:mod:`fleet.livestate`) are fed from, one copy.

A viewer is any object with the five handlers of :class:`FleetSink` (raw payloads in, as they come
on the keys of :mod:`fleet.keys`): :func:`subscribe` declares the subscribers on a session and asks
the coordinator for what a late viewer missed (the plan in force, the roster).
"""

from __future__ import annotations

import logging
from typing import Protocol

__all__ = ["FleetSink", "Feed", "subscribe", "fetch_plan", "fetch_roster"]

log = logging.getLogger(__name__)


class FleetSink(Protocol):
    """What a viewer of the fleet takes; called from Zenoh's threads."""

    def on_status(self, payload: bytes) -> None: ...

    def on_plan(self, payload: bytes) -> None: ...

    def on_event(self, payload: bytes) -> None: ...

    def on_alive(self, vehicle: str, present: bool) -> None: ...

    def on_roster(self, payload: bytes) -> None: ...


def subscribe(session, view: FleetSink) -> list:
    """Subscribers that keep ``view`` up to date; close them (or the session) to stop."""
    import zenoh

    from fleet import keys

    def alive_sample(sample) -> None:
        try:
            vid = keys.vehicle_of(str(sample.key_expr))
        except ValueError:
            return
        view.on_alive(vid, sample.kind == zenoh.SampleKind.PUT)

    subs = [session.declare_subscriber(keys.ALL_STATUS, lambda s: view.on_status(s.payload.to_bytes())),
            session.declare_subscriber(keys.PLAN, lambda s: view.on_plan(s.payload.to_bytes())),
            session.declare_subscriber(keys.EVENTS, lambda s: view.on_event(s.payload.to_bytes())),
            session.liveliness().declare_subscriber(keys.ALL_ALIVE, alive_sample, history=True)]
    fetch_plan(session, view)
    fetch_roster(session, view)
    return subs


class Feed:
    """A Zenoh session of its own (opened from ``settings``, :class:`fleet.zconfig.ZenohSettings`) and the
    subscriptions that keep ``view`` up to date: a live viewer's whole link to the fleet; :meth:`close`
    ends both (again: nothing)."""

    def __init__(self, settings, view: FleetSink) -> None:
        from fleet.zconfig import open_session

        self.session = open_session(settings)
        try:
            self._subs = subscribe(self.session, view)
        except Exception:
            self.session.close()
            raise

    def close(self) -> None:
        for s in self._subs:
            try:
                s.undeclare()
            except Exception:   # the session may be closing already: nothing left to undeclare
                pass
        self._subs = []
        if self.session is not None:
            self.session.close()
            self.session = None


def fetch_plan(session, view: FleetSink, timeout_s: float = 2.0) -> None:
    """The plan in force now, from the coordinator (it answers queries of the plan key), so a
    viewer that joins mid-run shows progress at once; later plans come on the key itself."""
    from fleet import keys

    _ask(session, keys.PLAN, view.on_plan, timeout_s)


def fetch_roster(session, view: FleetSink, timeout_s: float = 2.0) -> None:
    """Every vehicle the coordinator has heard, the lost ones with since when (:mod:`fleet.roster`)."""
    from fleet import keys

    _ask(session, keys.ROSTER, view.on_roster, timeout_s)


def _ask(session, key: str, handle, timeout_s: float) -> None:
    try:
        for reply in session.get(key, timeout=timeout_s):
            if reply.ok is not None:
                handle(reply.ok.payload.to_bytes())
    except Exception as exc:  # no coordinator answering is fine
        log.debug("no answer on %s from a coordinator: %s", key, exc)
