"""What a rover does when its run ends, done by its bridge (``--on-end hold|rtl|disarm``).

The run ends for the bridge, once per run, at the first of:

- the coordinator's ``finished`` event on ``mtusp/events`` (complete, aborted, interrupted by
  Ctrl-C, timed out...);
- the coordinator's liveliness token (``mtusp/coordinator``) gone for ``grace_s`` after it was
  seen (the coordinator crashed or its machine went: nobody is left to say the run ended);
- the bridge itself stopping (SIGTERM, SIGINT, its parent gone) while its rover holds a mission.

:class:`EndWatch` calls ``apply(why)`` (on its own thread, never a Zenoh callback's) the first
time; :meth:`EndWatch.rearm` (a new assignment: a new run) lets the next end act again.
"""

from __future__ import annotations

import json
import logging
import threading
from typing import Callable

from fleet import keys
from fleet.zconfig import undeclare_all

log = logging.getLogger(__name__)


class EndWatch:
    def __init__(self, session, apply: Callable[[str], None], *, grace_s: float = 5.0) -> None:
        self._apply = apply
        self._grace_s = float(grace_s)
        self._lock = threading.Lock()
        self._armed = False
        self._done = False
        self._seen_coordinator = False
        self._gone: threading.Timer | None = None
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
            if sample.kind == zenoh.SampleKind.PUT:
                self._seen_coordinator = True
                return
            if not self._seen_coordinator:
                return
            self._gone = threading.Timer(self._grace_s, self.fire, args=("coordinator gone",))
            self._gone.daemon = True
            self._gone.start()

    def close(self) -> None:
        with self._lock:
            if self._gone is not None:
                self._gone.cancel()
        undeclare_all(self._subs)
