"""The coordinator's event bus: every event, in order, to every subscriber.

The coordinator publishes typed events (:mod:`fleet.events`); subscribers are called in
the order they subscribed, on the publishing thread (the coordinator's loop). The Zenoh
publisher and the run recorder subscribe when the coordinator opens; the application
(a printer, the demo's fault injection, a test) subscribes with :meth:`EventBus.subscribe`.
"""

from __future__ import annotations

import logging
import threading
from typing import Callable

from fleet.events import FleetEvent

log = logging.getLogger(__name__)

Subscriber = Callable[[FleetEvent], None]


class EventBus:
    """Keeps the history of a run's events and fans each out to the subscribers."""

    def __init__(self) -> None:
        self._subscribers: list[Subscriber] = []
        self._history: list[FleetEvent] = []
        self._lock = threading.Lock()

    def subscribe(self, callback: Subscriber) -> Callable[[], None]:
        """Call ``callback(event)`` for every event from now on; returns a function that unsubscribes."""
        with self._lock:
            self._subscribers.append(callback)

        def unsubscribe() -> None:
            with self._lock:
                if callback in self._subscribers:
                    self._subscribers.remove(callback)
        return unsubscribe

    def publish(self, event: FleetEvent) -> None:
        """Record ``event`` and hand it to every subscriber (an exception in one propagates)."""
        with self._lock:
            self._history.append(event)
            subscribers = list(self._subscribers)
        log.info("event %s %s", event.kind, event.payload())
        for callback in subscribers:
            callback(event)

    @property
    def history(self) -> tuple[FleetEvent, ...]:
        """Every event published so far, in order."""
        with self._lock:
            return tuple(self._history)
