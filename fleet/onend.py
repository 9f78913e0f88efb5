"""What a rover does when its run ends, done by its bridge (``--on-end hold|rtl|disarm``).

The run ends for the bridge, once per run, at the first of:

- the coordinator's ``finished`` event on ``mtusp/events`` (complete, aborted, interrupted by
  Ctrl-C, timed out...);
- the coordinator's liveliness token (``mtusp/coordinator``) gone for ``grace_s`` after it was
  seen (the coordinator crashed or its machine went: nobody is left to say the run ended), counted
  only while the bridge's own link to its routers is up (``upstream``, :mod:`fleet.connectivity`):
  a bridge that lost its router cannot see the coordinator, which is no sign that it went, so
  its rover drives on through the outage and the grace starts again when the link is back;
- the bridge itself stopping (SIGTERM, SIGINT) while its rover holds a mission.

A bridge started by ``mtusp run`` (``--exit-with-parent``) whose parent is gone (the coordinator's
process killed) does not stop at once while its rover holds a mission: the rover drives on, and the
bridge stops once the run has ended for it (:meth:`EndWatch.run_over`): a restarted coordinator
(``mtusp run --resume``) that comes within ``grace_s`` takes it back, and its run's end acts as any;
no coordinator within ``grace_s`` is the coordinator gone.

:class:`EndWatch` calls ``apply(why)`` (on its own thread, never a Zenoh callback's) the first
time; :meth:`EndWatch.rearm` (a new assignment: a new run) lets the next end act again.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from typing import Callable

from fleet import keys
from fleet.zconfig import undeclare_all

log = logging.getLogger(__name__)

DEFAULT_GRACE_S = 10.0
"""How long the coordinator may be gone before the run counts as ended (``--on-end-grace``): a
restarted coordinator (``mtusp run --resume``) took the fleet back 2.1-4.6 s after the kill on two
loaded cores (``tools/bench_resume.py``), so 5 s left no margin; a truly gone one leaves the rovers
driving their missions this long."""


class EndWatch:
    def __init__(self, session, apply: Callable[[str], None], *, grace_s: float = DEFAULT_GRACE_S,
                 upstream: bool = False) -> None:
        from fleet.connectivity import Connectivity

        self._apply = apply
        self._grace_s = float(grace_s)
        self._lock = threading.Lock()
        self._armed = False
        self._done = False
        self._seen_coordinator = False
        self._present = False      # a coordinator's token is there now
        self._absent_since = 0.0   # monotonic: when it went
        self._acting = False       # the on-end action is being done
        self._gone: threading.Timer | None = None
        self._up_since: float | None = 0.0  # monotonic: since when our own link is up (None: down now)
        self._via_router = False   # our session has reached the fleet through a router
        self._link = Connectivity(session, upstream=upstream, on_change=self._link_changed)
        self._routed()
        self._subs = [session.declare_subscriber(keys.EVENTS, self._event),
                      session.liveliness().declare_subscriber(keys.COORDINATOR, self._liveliness, history=True)]

    def rearm(self) -> None:
        """The rover got a mission: the next end of a run acts."""
        with self._lock:
            self._armed, self._done = True, False

    def skip(self, why: str) -> None:
        """This run's end needs no action on the rover (it was sent home: RTL is left alone)."""
        with self._lock:
            self._done = True
        log.info("the run's end will not act on this rover: %s", why)

    def fire(self, why: str, wait: bool = False) -> None:
        """End the run for this rover now (once); ``wait``: on the calling thread."""
        with self._lock:
            if not self._armed or self._done:
                return
            self._done = True
            self._acting = True
        log.info("run ended for this rover: %s", why)
        if wait:
            self._safe_apply(why)
        else:
            threading.Thread(target=self._safe_apply, args=(why,), name="on-end", daemon=True).start()

    def _safe_apply(self, why: str) -> None:
        try:
            self._apply(why)
        except Exception as exc:  # the link may be gone too: say so, nothing else can be done
            log.error("on-end action failed (%s): %s", why, exc)
        finally:
            with self._lock:
                self._acting = False

    def in_run(self) -> bool:
        """The rover holds a mission of a run that has not ended for it (or whose end is being done)."""
        with self._lock:
            return self._armed and (not self._done or self._acting)

    def run_over(self, stop: threading.Event, poll_s: float = 0.1) -> None:
        """Return once the run has ended for this rover (or ``stop`` is set): at its end as above, or
        when no coordinator has been there for ``grace_s`` while our own link was up (one that was
        never seen included)."""
        absent_since = None
        while self.in_run() and not stop.wait(poll_s):
            with self._lock:
                present = self._present
            now = time.monotonic()
            absent_since = None if present else (absent_since or now)
            start = None if absent_since is None else self._counts_from(absent_since)
            if start is not None and now - start >= self._grace_s:
                self.fire("coordinator gone", wait=True)

    def _link_changed(self, up: bool, now_ns: int) -> None:
        with self._lock:
            self._up_since = time.monotonic() if up else None
        if up:
            self._routed()

    def _routed(self) -> bool:
        """Whether our session has reached the fleet through a router: then our link down is the
        router's outage, not the coordinator gone. A bridge connected to the coordinator itself (the
        hub of ``mtusp run``, a peer) loses its link with the coordinator: that is the coordinator gone."""
        if not self._via_router:
            from fleet.connectivity import describe

            try:
                self._via_router = bool(describe(self._link.session).routers)
            except Exception:  # the session may be closing
                pass
        return self._via_router

    def _counts_from(self, absent_since: float) -> float | None:
        """From when an absence since ``absent_since`` counts: not before our own link was last back;
        None while it is down behind a router (nothing about the coordinator can be seen)."""
        if not self._link.check():
            return None if self._routed() else absent_since
        with self._lock:
            up = self._up_since
        return None if up is None else max(absent_since, up)

    def _gone_check(self) -> None:
        """The coordinator's token went a while ago: fire once it has been gone ``grace_s`` while our
        link was up, else look again when that could be."""
        with self._lock:
            if self._present or self._done:
                return
            since = self._absent_since
        start = self._counts_from(since)
        left = 0.25 if start is None else start + self._grace_s - time.monotonic()
        if start is not None and left <= 0:
            self.fire("coordinator gone")
            return
        with self._lock:
            if self._present or self._done:
                return
            self._gone = threading.Timer(left, self._gone_check)
            self._gone.daemon = True
            self._gone.start()

    def _event(self, sample) -> None:
        try:
            data = json.loads(sample.payload.to_bytes())
        except (ValueError, AttributeError):
            return
        if isinstance(data, dict) and data.get("kind") == "finished":
            self.fire(f"run {data.get('outcome', 'ended')}")

    def _liveliness(self, sample) -> None:
        import zenoh

        with self._lock:
            if self._gone is not None:
                self._gone.cancel()
                self._gone = None
            self._present = sample.kind == zenoh.SampleKind.PUT
            if self._present:
                self._seen_coordinator = True
                return
            if not self._seen_coordinator:
                return
            self._absent_since = time.monotonic()
            self._gone = threading.Timer(self._grace_s, self._gone_check)
            self._gone.daemon = True
            self._gone.start()

    def close(self) -> None:
        with self._lock:
            if self._gone is not None:
                self._gone.cancel()
        self._link.close()
        undeclare_all(self._subs)
