"""Is the coordinator's own session still connected to the fleet? (as opposed to a rover gone)

A session that reaches the fleet through routers (client mode, or ``connect`` endpoints) is
*upstream*: when its transports close (a router restarted, the ground station's network
went), every rover's liveliness token disappears with them, although no rover went
anywhere. :class:`Connectivity` watches the session's own transports (Zenoh's transport
events, and ``session.info.transports()`` polled) and reports each change to
``on_change(online, now_ns)``. A session that is the hub (it listens, the bridges connect to
it) is always online: when its transports go, the rovers went.

:func:`describe` says what the session is connected to, for the operator.
"""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass
from typing import Callable

log = logging.getLogger(__name__)


@dataclass(frozen=True, kw_only=True)
class LinkPeers:
    """Who a session is connected to: ``zid@locator`` per router and per peer."""

    routers: tuple[str, ...]
    peers: tuple[str, ...]

    @property
    def any(self) -> bool:
        return bool(self.routers or self.peers)


def describe(session) -> LinkPeers:
    """The routers and peers ``session`` has a transport to, with the remote locator of each."""
    info = session.info
    where: dict[str, list[str]] = {}
    try:
        for link in info.links():
            where.setdefault(str(link.zid), []).append(str(link.dst))
    except Exception:  # an older zenoh without links()
        pass
    routers, peers = [], []
    for t in info.transports():
        zid = str(t.zid)
        name = zid[:8] + ("@" + ",".join(sorted(set(where[zid]))) if zid in where else "")
        (routers if str(t.whatami).lower().endswith("router") else peers).append(name)
    return LinkPeers(routers=tuple(sorted(routers)), peers=tuple(sorted(peers)))


class Connectivity:
    """Tracks whether ``session`` reaches the fleet; ``upstream`` False means always online."""

    def __init__(self, session, *, upstream: bool, on_change: Callable[[bool, int], None]) -> None:
        self.session = session
        self.upstream = upstream
        self._on_change = on_change
        self._lock = threading.Lock()
        self._online = True
        self._listener = None
        if upstream:
            self._online = self._transports_open()
            try:
                self._listener = session.info.declare_transport_events_listener(self._event)
            except Exception as exc:  # an older zenoh: polling alone
                log.debug("no transport events (%s); polling the session's transports", exc)

    def _event(self, event) -> None:
        """A transport opened or closed. The session's list may not show it yet when the event
        comes, so the event itself says which transport is new or gone."""
        kind = str(getattr(event, "kind", ""))
        try:
            zid = str(event.transport.zid)
        except Exception:
            zid = None
        if kind.endswith("PUT"):
            self.check(opened=True)
        else:
            self.check(gone=zid if kind.endswith("DELETE") else None)

    def _transports_open(self, gone: str | None = None) -> bool:
        """Whether a transport is open (other than ``gone``, one just reported closed)."""
        try:
            return any(str(t.zid) != gone for t in self.session.info.transports())
        except Exception:  # the session is closing
            return False

    @property
    def online(self) -> bool:
        return self._online

    def check(self, now_ns: int | None = None, *, opened: bool = False, gone: str | None = None) -> bool:
        """Poll the session's transports now (``opened``: one was just reported open; ``gone``: the zid
        of one just reported closed); report a change; whether it is online."""
        if not self.upstream:
            return True
        now = time.monotonic_ns() if now_ns is None else now_ns
        up = opened or self._transports_open(gone)
        with self._lock:
            changed = up != self._online
            self._online = up
        if changed:
            log.warning("zenoh link %s", "back" if up else "lost: no router or peer reachable")
            self._on_change(up, now)
        return up

    def close(self) -> None:
        if self._listener is not None:
            try:
                self._listener.undeclare()
            except Exception:
                pass
            self._listener = None


UNREACHABLE_SAY_S = 10.0  # how often a process waiting for its router says so again


def open_when_reachable(settings, stop: threading.Event, *, who: str, retry_s: float = 1.0):
    """Open a Zenoh session (:func:`fleet.zconfig.open_session`), waiting while none of the routers
    it connects to is up: a bridge started before its router (or while the network is down)
    connects when the router comes, logging a warning that names the endpoints when it starts to
    wait and every :data:`UNREACHABLE_SAY_S` after. Any other failure raises at once. None when
    ``stop`` is set while waiting."""
    from fleet.errors import UnreachableError
    from fleet.zconfig import open_session

    t0 = said = None
    while not stop.is_set():
        try:
            session = open_session(settings)
        except UnreachableError as exc:
            now = time.monotonic()
            if said is None or now - said >= UNREACHABLE_SAY_S:
                t0 = now if t0 is None else t0
                log.warning("%s: waiting for its zenoh router (%.0f s so far): %s", who, now - t0, exc)
                said = now
            stop.wait(retry_s)
            continue
        if t0 is not None:
            log.warning("%s: zenoh router reached after %.1f s", who, time.monotonic() - t0)
        return session
    return None
